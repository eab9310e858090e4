"""sprayplan: look-ahead trajectory planning for spray-painting robots.

Data flows one way::

    scenario -> CartesianPath -> PathSamples -> JointPath (IK) -> speed profile
             -> Trajectory -> check / CSV / report

The top-level entry points are :func:`sprayplan.plan` and :func:`sprayplan.load_scenario`.
"""

__version__ = "0.1.0"
