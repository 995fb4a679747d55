"""``pavnav batch ZONES TRIPS.csv -o routes.csv|geojson|gpkg``: plan a fleet's trips on one prepared
:class:`~nfz.Airspace`, in this process, on ``--workers N`` local processes or on a Dask cluster
(``--scheduler tcp://...``), writing every trip's outcome as it finishes.

The trips file is CSV with a header holding ``id,from_lon,from_lat,to_lon,to_lat`` (other columns are
ignored).  A malformed row is named on stderr and recorded as refused (``bad-input``) while the others
plan, or stops the command with ``--strict``; a repeated id is an error (exit 2) before anything is
planned.  Outcomes are appended to the output as their chunk finishes (a crash keeps the finished trips)
and ``--resume`` skips the ids already in it.  ``ZONES`` may also be an airspace saved with
``--save-airspace`` (then it is loaded, already filtered and prepared).  The summary line gives the trips
planned, the refused ones by reason and the time.  Exit status: 0 when the batch ran (refused trips
included), 2 for bad arguments or input.
"""

from __future__ import annotations

import argparse
import collections
import csv
import json
import math
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from . import _cliopts
from .airspace import _MAGIC, Airspace, TripOutcome
from .cli import UsageError, _notes, _read, _when
from .semantics import PROFILES, authorised_zones

__all__ = ["add_parser", "run"]

_COLUMNS = ("id", "from_lon", "from_lat", "to_lon", "to_lat")
_FIELDS = (
    "id",
    "status",
    "reason",
    "from_lon",
    "from_lat",
    "to_lon",
    "to_lat",
    "length_m",
    "geodesic_length_m",
)


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``batch`` on the ``pavnav`` sub-command parsers."""
    p = sub.add_parser(
        "batch", parents=[common], help="plan many trips from a CSV on one prepared airspace (also on Dask)"
    )
    p.add_argument("trips", metavar="TRIPS.csv", help="CSV with columns id,from_lon,from_lat,to_lon,to_lat")
    p.add_argument("-o", "--output", required=True, metavar="ROUTES", help="routes.csv, .geojson or .gpkg")
    p.add_argument("--margin", type=float, default=150.0, help="clearance from every zone, metres (150)")
    p.add_argument(
        "--altitude", metavar="H|LOW,HIGH", help="flight altitude or band: 120, 120m, 400ft, FL65 (see plan)"
    )
    p.add_argument("--altitude-ref", choices=["AGL", "AMSL"], help="reference of --altitude (AGL)")
    p.add_argument("--ground", metavar="M|MIN,MAX", help="ground elevation AMSL, m or ft (see plan)")
    p.add_argument(
        "--profile",
        choices=sorted(PROFILES),
        default="strict",
        help="which zone categories are obstacles (see plan)",
    )
    p.add_argument(
        "--authorised",
        action="append",
        default=[],
        metavar="NAME|ID|CATEGORY",
        help="passable zone; repeatable",
    )
    p.add_argument("--time", metavar="ISO", help="keep zones active then (see plan)")
    p.add_argument("--restrictions", metavar="T1,T2", help="only zones of these restriction types")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (1)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="plan on this Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--tile-radius", type=float, default=150.0, metavar="KM", help="tile radius, km (150)")
    p.add_argument("--resume", action="store_true", help="skip the trips already in the output")
    p.add_argument("--strict", action="store_true", help="stop at the first malformed trip row")
    p.add_argument("--save-airspace", metavar="FILE", help="save the prepared airspace for later batches")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


# ----------------------------------------------------------------------------------------------
# Trips


def _read_trips(path: str, strict: bool) -> tuple[list[tuple[Any, Any, Any]], list[TripOutcome], int]:
    """The trips of a CSV file, a ``bad-input`` outcome for each malformed row with an id, and the number
    of malformed rows without one (with ``strict``, :class:`UsageError` at the first malformed row)."""
    try:
        f = open(path, newline="", encoding="utf-8-sig")
    except OSError as err:
        raise UsageError(f"TRIPS {path!r}: cannot read: {err.strerror or err}") from err
    with f:
        reader = csv.DictReader(f)
        missing = [c for c in _COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise UsageError(
                f"TRIPS {path!r} must have a header with columns {','.join(_COLUMNS)}, but it lacks "
                f"{missing} (found {reader.fieldnames})"
            )
        trips, bad, rows, anonymous = [], [], {}, 0
        for row in reader:
            line = reader.line_num
            tid = (row.get("id") or "").strip()
            if not tid:
                problem = "`id` is empty"
            else:
                if tid in rows:
                    raise UsageError(
                        f"TRIPS {path!r}: trip id {tid!r} is repeated (rows {rows[tid]} and {line})"
                    )
                rows[tid] = line
                problem = None
                values = []
                for c in _COLUMNS[1:]:
                    text = row.get(c)
                    try:
                        v = float(text)  # type: ignore[arg-type]
                    except (TypeError, ValueError):
                        problem = f"`{c}` must be a number, but found {text!r}"
                        break
                    limit = 90.0 if c.endswith("lat") else 360.0
                    if not (math.isfinite(v) and abs(v) <= limit):
                        problem = (
                            f"`{c}` must be finite degrees with |{c[-3:]}| <= {limit:g}, but found {text!r}"
                        )
                        break
                    values.append(v)
            if problem is None:
                trips.append((tid, (values[0], values[1]), (values[2], values[3])))
                continue
            text = f"TRIPS {path!r} line {line}" + (f" (id {tid!r})" if tid else "") + f": {problem}"
            if strict:
                raise UsageError(text)
            what = "recorded as bad-input" if tid else "left out (no id to record it under)"
            print(f"pavnav: {text}; {what}, the other trips go on", file=sys.stderr)
            if tid:
                bad.append(TripOutcome(tid, None, None, None, "bad-input", text))
            else:
                anonymous += 1
    return trips, bad, anonymous


# ----------------------------------------------------------------------------------------------
# Outputs: each keeps the file valid after every write, and lists the ids it already holds.


def _record(o: TripOutcome) -> dict[str, Any]:
    r = o.route
    ends = [*(o.start or (None, None)), *(o.goal or (None, None))]
    return {
        "id": str(o.id),
        "status": "planned" if o.ok else "refused",
        "reason": o.reason or "",
        "from_lon": ends[0],
        "from_lat": ends[1],
        "to_lon": ends[2],
        "to_lat": ends[3],
        "length_m": None if r is None else round(r.length, 3),
        "geodesic_length_m": None if r is None else round(r.geodesic_length, 3),
        "message": o.message,
    }


class _CsvOut:
    """CSV, one row per trip, the route as a WKT ``LINESTRING`` in column ``wkt``."""

    fields = (*_FIELDS, "message", "wkt")

    def __init__(self, path: Path, resume: bool) -> None:
        rows: list[dict[str, str]] = []
        if resume and path.exists():
            with open(path, newline="", encoding="utf-8") as f:
                text = f.read()
            if text and not text.endswith("\n"):  # a row cut short by a crash: planned again
                text = text[: text.rfind("\n") + 1]
            reader = csv.DictReader(text.splitlines(keepends=True))
            rows = [r for r in reader if r.get("id") and r.get("wkt") is not None]
        self.done = {r["id"] for r in rows}
        self.f = open(path, "w", newline="", encoding="utf-8")
        self.w = csv.DictWriter(self.f, fieldnames=self.fields)
        self.w.writeheader()
        self.w.writerows(rows)
        self.f.flush()

    def write(self, outcomes: list[TripOutcome]) -> None:
        for o in outcomes:
            rec = _record(o)
            wp = o.route.waypoints if o.route is not None else None
            rec["wkt"] = (
                "" if wp is None else "LINESTRING (" + ", ".join(f"{x!r} {y!r}" for x, y in wp.tolist()) + ")"
            )
            self.w.writerow({k: "" if v is None else v for k, v in rec.items()})
        self.f.flush()

    def close(self) -> None:
        self.f.close()


class _GeoJsonOut:
    """A GeoJSON FeatureCollection with one Feature a line, closed after every write (always valid)."""

    head, tail = '{"type": "FeatureCollection", "features": [\n', "\n]}\n"

    def __init__(self, path: Path, resume: bool) -> None:
        features: list[str] = []
        if resume and path.exists():
            for line in path.read_text(encoding="utf-8").splitlines():
                line = line.strip().rstrip(",")
                if line.startswith('{"type": "Feature"'):
                    try:
                        json.loads(line)
                    except ValueError:
                        continue  # a line cut short by a crash: planned again
                    features.append(line)
        self.done = {str(json.loads(x)["properties"]["id"]) for x in features}
        self.f = open(path, "w", encoding="utf-8")
        self.count = len(features)
        self.f.write(self.head + ",\n".join(features) + self.tail)
        self.f.flush()

    def write(self, outcomes: list[TripOutcome]) -> None:
        lines = []
        for o in outcomes:
            geom = None
            if o.route is not None:
                geom = {"type": "LineString", "coordinates": o.route.waypoints.tolist()}
            lines.append(json.dumps({"type": "Feature", "geometry": geom, "properties": _record(o)}))
        if not lines:
            return
        self.f.seek(self.f.tell() - len(self.tail))  # over the closing brackets (ASCII: bytes = chars)
        self.f.write(("" if self.count == 0 else ",\n") + ",\n".join(lines) + self.tail)
        self.f.truncate()
        self.f.flush()
        self.count += len(lines)

    def close(self) -> None:
        self.f.close()


class _GpkgOut:
    """A GeoPackage layer ``routes`` (pyogrio), appended to at every write."""

    def __init__(self, path: Path, resume: bool) -> None:
        try:
            from pyogrio import raw
        except ImportError as err:
            raise UsageError(
                "-o/--output .gpkg needs pyogrio (pip install pyogrio); or write .geojson or .csv"
            ) from err
        self.raw, self.path = raw, path
        self.done: set[str] = set()
        self.exists = resume and path.exists()
        if self.exists:
            fields = raw.read(str(path), layer="routes", columns=["id"], read_geometry=False)[3]
            self.done = {str(x) for x in fields[0]}
        elif path.exists():
            path.unlink()

    def write(self, outcomes: list[TripOutcome]) -> None:
        import numpy as np
        import shapely

        if not outcomes:
            return
        recs = [_record(o) for o in outcomes]
        geoms = np.array(
            [None if o.route is None else shapely.to_wkb(o.route.linestring) for o in outcomes], dtype=object
        )
        names = [*_FIELDS, "message"]
        data = []
        for k in names:
            col = [r[k] for r in recs]
            if k in ("id", "status", "reason", "message"):
                data.append(np.array(col, dtype=object))
            else:
                data.append(np.array([np.nan if v is None else v for v in col], dtype=np.float64))
        self.raw.write(
            str(self.path),
            geoms,
            data,
            names,
            layer="routes",
            driver="GPKG",
            geometry_type="LineString",
            crs="EPSG:4326",
            append=self.exists,
        )
        self.exists = True

    def close(self) -> None:
        pass


_WRITERS = {".csv": _CsvOut, ".geojson": _GeoJsonOut, ".json": _GeoJsonOut, ".gpkg": _GpkgOut}


def _chunked(outcomes: Iterable[TripOutcome], seconds: float) -> Iterator[list[TripOutcome]]:
    """Outcomes in lists, one at least every ``seconds`` (or 200 outcomes)."""
    buf: list[TripOutcome] = []
    t = time.perf_counter()
    for o in outcomes:
        buf.append(o)
        if len(buf) >= 200 or time.perf_counter() - t >= seconds:
            yield buf
            buf, t = [], time.perf_counter()
    if buf:
        yield buf


# ----------------------------------------------------------------------------------------------
# The command


def _airspace(args: argparse.Namespace) -> tuple[Airspace, str]:
    with open(args.zones, "rb") as f:
        saved = f.read(len(_MAGIC)) == _MAGIC
    if saved:
        given = [f for f in ("altitude", "ground", "time", "restrictions") if getattr(args, f) is not None]
        given += [f for f in ("authorised",) if getattr(args, f)]
        given += [f for f in ("profile",) if getattr(args, f) != "strict"]
        if given:
            raise UsageError(
                f"ZONES {args.zones!r} is a prepared airspace, already filtered: --{given[0]} cannot apply"
            )
        air = Airspace.load(args.zones)
        if air.margin != args.margin:
            raise UsageError(
                f"ZONES {args.zones!r} was prepared with margin {air.margin:g} m, "
                f"but --margin is {args.margin:g}"
            )
        return air, f"prepared airspace {args.zones} ({len(air.zones)} zones)"
    restrictions = None if args.restrictions is None else [r for r in args.restrictions.split(",") if r]
    if restrictions == []:
        raise UsageError(f"--restrictions must name at least one type, but found {args.restrictions!r}")
    altitude, args.altitude_ref, args.altitude = _cliopts.altitude_arg(args.altitude, args.altitude_ref)
    ground = _cliopts.ground_arg(args.ground)
    zf = _read(args, "raise")
    _notes(zf)
    authorised_zones(zf, args.authorised, argument="--authorised")  # unknown names: exit 2, close matches
    air = Airspace(
        zf,
        margin=args.margin,
        altitude=altitude,
        altitude_ref=args.altitude_ref,
        ground=ground,
        when=_when(args.time),
        restrictions=restrictions,
        profile=args.profile,
        authorised=args.authorised,
        tile_radius=args.tile_radius * 1e3,
    )
    return air, f"{len(air.zones)} obstacles of {len(zf)} zones"


def run(args: argparse.Namespace) -> int:
    """Run ``pavnav batch``; returns the exit status."""
    t0 = time.perf_counter()
    if not (math.isfinite(args.margin) and args.margin >= 0):
        raise UsageError(f"--margin must be a non-negative number of metres, but found {args.margin!r}")
    if args.workers < 1:
        raise UsageError(f"--workers must be a positive integer, but found {args.workers!r}")
    if not (math.isfinite(args.tile_radius) and 20 <= args.tile_radius <= 1000):
        raise UsageError(f"--tile-radius must be between 20 and 1000 km, but found {args.tile_radius!r}")
    out = Path(args.output)
    kind = _WRITERS.get(out.suffix.lower())
    if kind is None:
        raise UsageError(f"-o/--output must end in one of {sorted(_WRITERS)}, but found {args.output!r}")
    if out.is_dir() or not out.parent.is_dir():
        raise UsageError(f"-o/--output {args.output!r} must be a file in an existing folder")
    for given in (args.zones, args.trips):
        if out.exists() and out.resolve() == Path(given).resolve():
            raise UsageError(f"-o/--output {args.output!r} is an input file: it would be overwritten")
    if out.exists() and not args.resume:
        raise UsageError(f"-o/--output {args.output!r} exists: pass --resume to continue it, or remove it")
    trips, bad, anonymous = _read_trips(args.trips, args.strict)
    air, what = _airspace(args)
    writer = kind(out, args.resume)
    try:
        skipped = sum(t[0] in writer.done for t in trips) + sum(str(o.id) in writer.done for o in bad)
        todo = [t for t in trips if t[0] not in writer.done]
        writer.write([o for o in bad if str(o.id) not in writer.done])
        counts: collections.Counter[str] = collections.Counter(
            "bad-input" for o in bad if str(o.id) not in writer.done
        )
        from .fleet import iter_batch

        bar = None
        if not args.no_progress:
            try:
                from tqdm import tqdm

                bar = tqdm(total=len(todo), unit="trip", file=sys.stderr, disable=None)
            except ImportError:  # the progress bar is optional (tqdm, in the evaluation extra)
                bar = None
        outcomes = iter_batch(air, todo, workers=args.workers, scheduler=args.scheduler)
        for chunk in _chunked(outcomes, 1.0):
            writer.write(chunk)
            counts.update(o.reason or "planned" for o in chunk)
            if bar is not None:
                bar.update(len(chunk))
        if bar is not None:
            bar.close()
    finally:
        writer.close()
    if args.save_airspace:
        air.save(args.save_airspace)
    planned = counts.pop("planned", 0)
    refused = ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))
    where = (
        f"Dask {args.scheduler}" if args.scheduler else f"{args.workers} worker" + "s" * (args.workers > 1)
    )
    print(
        f"planned {planned} of {planned + sum(counts.values())} trips"
        + (f" (refused {sum(counts.values())}: {refused})" if counts else "")
        + (f", {skipped} already in {args.output} skipped" if args.resume else "")
        + (f", {anonymous} malformed rows without an id left out" if anonymous else "")
        + f"; {what}, margin {air.margin:g} m, {len(air.prepared)} tiles; "
        f"{time.perf_counter() - t0:.1f} s on {where} -> {args.output}"
        + (f", airspace saved to {args.save_airspace}" if args.save_airspace else "")
    )
    return 0
