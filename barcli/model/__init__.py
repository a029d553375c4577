"""barcli's documents (pydantic v2), in COMPAS JSON layout. Lengths in metres, angles in radians."""

from .cell import Box, Cylinder, Mesh, RobotCell, RobotModel, Tool, Track
from .documents import (
    DOCUMENTS,
    Finding,
    content_hash,
    dumps_document,
    load_document,
    parse_document,
    read_json,
    save_document,
    to_document,
    write_atomic,
)
from .crossings import Crossing, close_pairs, crossings
from .geometry import (
    Frame,
    Line,
    bar_frame,
    bar_frames,
    distance_point_segment,
    point_segment_distances,
    segment_segment_distance,
    segment_segment_distances,
)
from .network import G_STANDARD, Bar, BarNetwork, Connector, Joint, Material, Node, Section, Support
from .plan import Action, Duration, FailureReport, JointTrajectory, JointTrajectoryPoint, Plan, Statistics, Step
from .request import PlanRequest

__all__ = [
    "content_hash",
    "Action", "Bar", "BarNetwork", "Box", "Connector", "Crossing", "Cylinder", "DOCUMENTS", "Duration", "FailureReport",
    "Finding", "Frame", "G_STANDARD", "Joint", "JointTrajectory", "JointTrajectoryPoint", "Line", "Material",
    "Mesh", "Node", "Plan", "PlanRequest", "RobotCell", "RobotModel", "Section", "Statistics", "Step",
    "Support", "Tool", "Track", "bar_frame", "bar_frames", "close_pairs", "crossings", "distance_point_segment", "dumps_document", "load_document",
    "parse_document", "point_segment_distances", "read_json", "save_document", "segment_segment_distance",
    "segment_segment_distances", "to_document", "write_atomic",
]
