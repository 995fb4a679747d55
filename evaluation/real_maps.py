"""Real published no-fly-zone maps from ``../shared/data/`` as planner scenes, in metres.

The ground-level zones (``ground_level`` true: a drone flying low must avoid them) of the Lake Geneva
and London GeoJSON subsets, read by :func:`nfz.read_zones` (invalid ones repaired: the Swiss data has
one self-intersecting zone) and projected to an :class:`nfz.LocalFrame` (azimuthal equidistant, centred
on the map: distances from the centre exact, others within 0.1 % over these few tens of km); margin
150 m. The first
start/goal pair of each is the route the data's README suggests; the others are random free points
over the map. The folder is looked up beside the repository (``PAVNAV_SHARED_DATA`` overrides it);
:func:`available` lists only the maps whose files are present.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import box

import nfz

from . import scenes

__all__ = ["MAPS", "available", "data_dir", "scene"]

#: family -> (file, suggested start lon/lat, suggested goal lon/lat)
MAPS = {
    "real-lake-geneva": ("ch_lake_geneva_flyland2016.geojson", (6.9106, 46.4312), (6.2300, 46.6100)),
    "real-london": ("uk_london_nats_eaip_20221229.geojson", (-0.5100, 51.4340), (0.0810, 51.5360)),
}
MARGIN = 150.0  # metres


def data_dir() -> Path:
    """``$PAVNAV_SHARED_DATA``, or ``../shared/data`` beside the repository root."""
    env = os.environ.get("PAVNAV_SHARED_DATA")
    return Path(env) if env else Path(__file__).resolve().parent.parent.parent / "shared" / "data"


def available() -> list[str]:
    """The real-map families whose data file is present."""
    return [name for name, (file, _, _) in MAPS.items() if (data_dir() / file).is_file()]


def scene(family: str, seed: int, *, pairs: int = 10) -> dict[str, Any]:
    """The real map ``family`` as a scene dict (see :func:`evaluation.scenes.scene`), in metres."""
    if family not in MAPS:
        raise ValueError(f"`family` must be one of {sorted(MAPS)}, but found {family!r}")
    file, start, goal = MAPS[family]
    path = data_dir() / file
    if not path.is_file():
        raise FileNotFoundError(f"real map {family!r} needs {path}, which is absent")
    lonlat = [z for z in nfz.read_zones(path, invalid="repair") if z.properties.get("ground_level")]
    frame = nfz.LocalFrame(*shapely.union_all([z.geometry for z in lonlat]).centroid.coords[0])
    zones = [frame.project(z.geometry) for z in lonlat]
    ends = frame.forward([start, goal]).tolist()
    region = box(*shapely.union_all(zones).bounds)
    rng = np.random.default_rng([seed, 7])
    ends += scenes.free_points(rng, 2 * (pairs - 1), zones, clearance=3 * MARGIN, region=region)
    return scenes.as_scene(family, seed, MARGIN, zones, None, ends)
