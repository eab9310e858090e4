"""Planning: the time law along a path (the paper's look-ahead) and its checks.

Owns the limits (:mod:`.limits`), the look-ahead passes (:mod:`.lookahead`), the filters
(:mod:`.filters`), the time law (:mod:`.timing`), the stages that have a compiled kernel, in
NumPy or compiled, one choice per plan (:mod:`.stages`), the dense trajectory and its limit
check (:mod:`.trajectory`), the planner with its stages (:mod:`.planner`), its settings and results
(:mod:`.results`), the baselines (:mod:`.baselines`: the controller's linear move, the
axis-limited move, TOPP-RA) and the one registry of name -> planner (:mod:`.methods`).

May import: :mod:`sprayplan.kinematics`, :mod:`sprayplan.kernels`, :mod:`sprayplan.errors`;
nothing above (no scenario, painting, cell, analysis, export, batch or CLI).
"""
