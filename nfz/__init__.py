"""Exact planar geometry and route planning around no-fly zones (myCopter D5.5, §4).

Everything public is re-exported here, so it reads ``nfz.plan``, ``nfz.Zone``, ``nfz.graham_scan``.
"""

import logging

from . import io
from .airspace import Airspace, TripOutcome
from .errors import (
    AirspaceFileError,
    EndpointInZoneError,
    InflationError,
    InvalidArgumentError,
    InvalidTypeError,
    InvalidZoneError,
    NFZError,
    NoPathError,
    OutsideCoverageError,
    ProjectionError,
    RecursionDepthError,
    UnsafeRouteError,
    ZoneFileError,
)
from .filters import (
    Applicability,
    DailyWindow,
    active_at,
    active_during,
    applies_at_altitude,
    filter_zones,
    has_restriction,
)
from .geo import GeoRoute, LocalFrame, check_lonlat_route, plan_lonlat
from .hull import GrahamStep, GrahamTrace, graham_scan, graham_scan_trace
from .io import ReadIssue, ZoneFile, read_zones
from .ondemand import OnDemandGraph
from .planning import plan, planners
from .predicates import (
    orient2d,
    orient2d_many,
    point_in_rings,
    segment_crosses_convex_interior,
    segment_sides,
    segments_intersect,
)
from .roadmap import RoadmapStep, RoadmapTrace, furthest_vertex, furthest_vertex_robust
from .route import Route
from .semantics import CATEGORIES, PROFILES, Profile, describe, obstacles
from .validation import Violation, validate_route
from .visibility import VisibilityGraph
from .zones import Zone, as_zones, inflate
from .zoneset import NearestBoundary, ZoneSet

__all__ = [
    "CATEGORIES",
    "PROFILES",
    "Airspace",
    "AirspaceFileError",
    "Applicability",
    "DailyWindow",
    "EndpointInZoneError",
    "GeoRoute",
    "GrahamStep",
    "GrahamTrace",
    "InflationError",
    "InvalidArgumentError",
    "InvalidTypeError",
    "InvalidZoneError",
    "LocalFrame",
    "NFZError",
    "NearestBoundary",
    "NoPathError",
    "OnDemandGraph",
    "OutsideCoverageError",
    "Profile",
    "ProjectionError",
    "ReadIssue",
    "RecursionDepthError",
    "RoadmapStep",
    "RoadmapTrace",
    "Route",
    "TripOutcome",
    "UnsafeRouteError",
    "Violation",
    "VisibilityGraph",
    "Zone",
    "ZoneFile",
    "ZoneFileError",
    "ZoneSet",
    "active_at",
    "active_during",
    "applies_at_altitude",
    "as_zones",
    "check_lonlat_route",
    "describe",
    "filter_zones",
    "furthest_vertex",
    "furthest_vertex_robust",
    "graham_scan",
    "graham_scan_trace",
    "has_restriction",
    "inflate",
    "io",
    "obstacles",
    "orient2d",
    "orient2d_many",
    "plan",
    "plan_lonlat",
    "planners",
    "point_in_rings",
    "read_zones",
    "segment_crosses_convex_interior",
    "segment_sides",
    "segments_intersect",
    "validate_route",
]

logging.getLogger("nfz").addHandler(logging.NullHandler())  # silent unless the application configures it
