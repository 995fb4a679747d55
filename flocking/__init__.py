"""Vectorised multi-agent flocking for agents with individual goals (myCopter D5.5, §2-3).

The model (:mod:`flocking.model`) is Olfati-Saber's (2006) flocking with the report's modifications for
agents with their own static goals; the simulator (:mod:`flocking.sim`) runs it in the report's five
stages over whole arrays of agents. Everything public is re-exported here.
"""

from . import animation, metrics, scenarios
from .control import Migration, RouteFollowing, ZoneRepulsion
from .errors import FlockingError, InvalidParameterError, InvalidStateError, InvalidTypeError
from .model import (
    bump,
    direction_coefficient,
    flocking_control,
    phi,
    phi_alpha,
    psi_alpha,
    sigma_grad,
    sigma_norm,
)
from .neighbours import NeighbourList, NeighbourSearch, dense_neighbours, select_neighbours
from .obstacles import BoundaryPoints, Obstacles
from .params import Direction, Params
from .routes import Routes
from .safety import Feasibility, InfeasibleStartError, SafetyFilter, SafetyOutput, SafetyRecord
from .sim import (
    DEFAULT_PIPELINE,
    ControlTerm,
    Observations,
    Pipeline,
    actuate,
    arrive,
    autopilot,
    integrate,
    select_stage,
    sense,
    simulate,
    step,
)
from .state import State, Trajectory
from .tiebreak import RightHandRule

__all__ = [
    "DEFAULT_PIPELINE",
    "BoundaryPoints",
    "ControlTerm",
    "Direction",
    "Feasibility",
    "FlockingError",
    "InfeasibleStartError",
    "InvalidParameterError",
    "InvalidStateError",
    "InvalidTypeError",
    "Migration",
    "NeighbourList",
    "NeighbourSearch",
    "Observations",
    "Obstacles",
    "Params",
    "Pipeline",
    "RightHandRule",
    "RouteFollowing",
    "Routes",
    "SafetyFilter",
    "SafetyOutput",
    "SafetyRecord",
    "State",
    "Trajectory",
    "ZoneRepulsion",
    "actuate",
    "animation",
    "arrive",
    "autopilot",
    "bump",
    "dense_neighbours",
    "direction_coefficient",
    "flocking_control",
    "integrate",
    "metrics",
    "phi",
    "phi_alpha",
    "psi_alpha",
    "scenarios",
    "select_neighbours",
    "select_stage",
    "sense",
    "sigma_grad",
    "sigma_norm",
    "simulate",
    "step",
]
