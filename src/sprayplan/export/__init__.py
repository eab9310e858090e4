"""Writers of planned trajectories, one per format, over one atomic-write helper.

:func:`write_trajectory` picks the writer from the file name (:func:`format_for`): CSV,
ROS 2 JointTrajectory as JSON or YAML, a ROS 2 bag (MCAP) or a NumPy ``.npz``.
"""

from .atomic import STDOUT, check_output_path, check_report_folder, write_output
from .bag import GUN_TOPIC, TRAJECTORY_TOPIC, write_bag
from .csv import csv_header, read_csv, write_csv
from .formats import FORMATS, format_for, write_trajectory
from .npz import write_npz
from .ros import trajectory_document, trajectory_message, write_json, write_yaml

__all__ = [
    "STDOUT",
    "check_output_path",
    "check_report_folder",
    "write_output",
    "csv_header",
    "read_csv",
    "write_csv",
    "FORMATS",
    "format_for",
    "write_trajectory",
    "trajectory_message",
    "trajectory_document",
    "write_json",
    "write_yaml",
    "write_bag",
    "TRAJECTORY_TOPIC",
    "GUN_TOPIC",
    "write_npz",
]
