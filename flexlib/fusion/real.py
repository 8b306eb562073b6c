"""Real recordings for Paper F (beyond the thesis): public camera and LiDAR data from PJLab-ADG/SensorsCalibration.

One name space for the notebook (``fl.fusion.real``); the code lives by concern:

* :mod:`.real_data` -- the data (``data/F_sensorscalib``), their provenance, the board and the sensor, and the
  loaders :func:`road_pair`, :func:`factory_scan`, :func:`factory_scans`;
* :mod:`.real_boards` -- the LiDAR pipeline of Sec. F.2.2 per board of a real scan (:func:`detect_factory_boards`,
  :func:`board_returns`, :func:`ring_bias`, :func:`hole_table`, :func:`pair_table`, :func:`board_summary`);
* :mod:`.real_study` -- tables over the dataset, the ray-cast study scenes beside them, and the checks of the
  road pair's projection (Sec. F.3);
* :mod:`.real_road` -- the road pair's calibrations side by side (upstream's initial values, upstream's manual
  result, the workbook's estimate) under two measures (lane correlation, edge alignment);
* :mod:`.real_plots` -- Fig. F.9 on the road pair and the factory-scan figure;
* :mod:`.cloud_files` (:func:`read_pcd`) and :mod:`.scan` (:func:`columns_from_azimuth`) -- generic LiDAR input.

The trimmed copy is written by ``flexlib/ingest/sensorscalib.py`` (``trim_sensorscalib``, formerly here), which
no analysis imports.
"""
from __future__ import annotations

from .cloud_files import read_pcd
from .real_boards import (FactoryBoard, board_returns, board_summary, detect_factory_boards, hole_table, pair_table,
                          ring_bias, wide_returns)
from .real_data import (FACTORY_BOARD, FACTORY_CROP_AZIMUTH_DEG, FACTORY_CROP_ELEVATION_DEG, FACTORY_HOLES,
                        FACTORY_N_COLUMNS, FACTORY_STATED_ACCURACY_M, SENSORSCALIB_COMMIT, SENSORSCALIB_DATASET,
                        SENSORSCALIB_REPOSITORY, RoadPair, factory_scan, factory_scans, road_pair)
from .real_plots import figure_factory, figure_road_pair
from .real_road import (EDGE_JUMP_M, EDGE_SIGMA_PX, edge_alignment, lane_correlation, lidar_depth_edges, manual_result,
                        road_calibration_scores, road_calibrations, workbook_estimate)
from .real_study import (FACTORY_BOARD_SPLIT_AZIMUTH_DEG, REAL_STUDY_CASES, _ground, compare_with_study,
                         factory_board_table, factory_hole_table, factory_ring_table, road_alignment_scores,
                         road_projection_check, study_board_table)
from .scan import columns_from_azimuth

__all__ = ["SENSORSCALIB_REPOSITORY", "SENSORSCALIB_COMMIT", "SENSORSCALIB_DATASET", "FACTORY_BOARD", "FACTORY_HOLES",
           "FACTORY_N_COLUMNS", "FACTORY_STATED_ACCURACY_M", "FACTORY_CROP_AZIMUTH_DEG", "FACTORY_CROP_ELEVATION_DEG",
           "FACTORY_BOARD_SPLIT_AZIMUTH_DEG", "REAL_STUDY_CASES", "RoadPair", "FactoryBoard", "read_pcd",
           "columns_from_azimuth", "road_pair", "factory_scan", "factory_scans", "road_projection_check",
           "road_alignment_scores", "wide_returns", "detect_factory_boards", "board_returns", "board_summary",
           "ring_bias", "hole_table", "pair_table", "factory_board_table", "factory_ring_table", "factory_hole_table",
           "study_board_table", "compare_with_study", "figure_road_pair", "figure_factory", "EDGE_JUMP_M",
           "EDGE_SIGMA_PX", "manual_result", "road_calibrations", "lidar_depth_edges", "lane_correlation",
           "edge_alignment", "workbook_estimate", "road_calibration_scores"]


def __getattr__(name: str):
    if name == "trim_sensorscalib":          # moved with the other writers of data/; analyses do not import them
        raise AttributeError("flexlib.fusion.real.trim_sensorscalib moved to the writers of data/: "
                             "flexlib/ingest/sensorscalib.py (module sensorscalib of the ingest package)")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
