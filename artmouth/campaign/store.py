"""A campaign's output directory: its manifest, the points done, the tidy table.

Layout of ``DIR``::

    campaign.json          which campaign this is, and its points (index, hash, axis values, input files)
    campaign.lock          while a run is on (:mod:`.lock`): its host and pid
    points/<hash>.json     one point's result (written last, atomically: the point is done when it reads back);
                           it repeats the manifest's header and its own entry, so a damaged manifest can be
                           rebuilt from the point files (:func:`repair`)
    points/<hash>.mcap     its run, when the campaign keeps MCAP files
    results.parquet        the tidy table: one row per point and quantity, with its uncertainty

A directory holding another campaign (another name in ``campaign.json`` or in its
point files), or files but no campaign, is refused before any point runs (unless
``force``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

from artmouth.errors import ArtmouthError, OutputFileError

from .lock import LOCK
from .points import POINT_FORMAT, LoadedCampaign, Point, versions
from .task import mcap_path, result_path

MANIFEST = "campaign.json"
TABLE = "results.parquet"


def check_directory(out_dir: Path, loaded: LoadedCampaign, force: bool = False) -> list[str]:
    """Refuse an output directory that holds another campaign, or other files (one line naming it), unless
    ``force``; returns warnings (a damaged manifest, rebuilt by the run)."""
    if not out_dir.exists():
        return []
    if not out_dir.is_dir():
        raise OutputFileError(f"{out_dir}: exists and is not a directory (a campaign writes a directory)")
    manifest = out_dir / MANIFEST
    if manifest.is_file():
        try:
            other = json.loads(manifest.read_text())
            name, file = other["name"], other.get("file")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            damage = f"{manifest}: damaged campaign manifest ({type(exc).__name__}: {exc})"
            names = {r.get("campaign", {}).get("name") for r in point_records(out_dir)} - {None}
            if names - {loaded.name} and not force:
                raise OutputFileError(f"{damage}, and its point files are of campaign {sorted(names)[0]!r}, not "
                                      f"{loaded.name!r}: choose another -o (--force runs it here anyway)") from None
            return [f"{damage}: rebuilt from the campaign file"]
        if name != loaded.name and not force:
            raise OutputFileError(f"{out_dir} holds another campaign ({name!r}, from {file}), "
                                  f"not {loaded.name!r}: choose another -o (--force runs it here anyway)")
        return []
    if any(p.name != LOCK for p in out_dir.iterdir()) and not force:
        names = {r.get("campaign", {}).get("name") for r in point_records(out_dir)} - {None}
        if names == {loaded.name}:  # the manifest is gone, the points are this campaign's
            return [f"{manifest}: missing: rebuilt from the campaign file"]
        raise OutputFileError(f"{out_dir}: not empty and holds no campaign ({MANIFEST} missing): choose another -o "
                              "(--force runs it here anyway)")
    return []


def manifest_header(loaded: LoadedCampaign) -> dict:
    """The manifest without its points: which campaign, from which file, what it keeps and analyses."""
    return {"format": POINT_FORMAT, "name": loaded.name, "file": str(loaded.path), "text": loaded.text,
            "base_protocol": loaded.base_name, "axes": loaded.campaign.axis_paths(),
            "axis_entries": loaded.campaign.axis_entries(),
            "keep": loaded.campaign.keep, "analyses": loaded.campaign.analyses,
            "extrapolate": None if loaded.campaign.extrapolate is None
            else loaded.campaign.extrapolate.model_dump(mode="json"), "versions": versions()}


def manifest_entry(point: Point) -> dict:
    """A point as the manifest lists it."""
    return {"index": point.index, "hash": point.hash, "values": point.values, "rates_pa_s": point.rates_pa_s,
            "span_pa": point.span_pa, "inputs": point.inputs, "interlocks": point.interlocks}


def write_manifest(out_dir: Path, loaded: LoadedCampaign) -> None:
    _write_manifest(out_dir, {**manifest_header(loaded), "points": [manifest_entry(p) for p in loaded.points]})


def _write_manifest(out_dir: Path, data: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / f"{MANIFEST}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, out_dir / MANIFEST)


def own_files(out_dir: Path) -> list[Path]:
    """The campaign's own files (manifest, table, lock, every file under points/): never a report's output."""
    out_dir = Path(out_dir)
    folder = out_dir / "points"
    return [out_dir / MANIFEST, out_dir / TABLE, out_dir / LOCK] + (sorted(folder.iterdir()) if folder.is_dir() else [])


def values_key(values: dict) -> str:
    """A point's axis values as one comparable text."""
    return json.dumps(values, sort_keys=True)


def what_changed(old_versions: dict | None, old_inputs: dict | None, point: Point) -> str:
    """Why ``point`` has another hash than the same point of an earlier manifest (one phrase)."""
    now = versions()
    changed = [f"{k} version {(old_versions or {}).get(k)} -> {v}" for k, v in now.items()
               if old_versions is not None and old_versions.get(k) != v]
    old_inputs = old_inputs or {}
    for role, info in point.inputs.items():
        before = old_inputs.get(role)
        if isinstance(before, dict) and before.get("sha256") != info["sha256"]:
            changed.append(f"{role} file {info['path']} changed")
    if old_versions is None or not old_inputs:
        changed.append("computed by an artmouth that recorded no versions or input files")
    return ", ".join(changed) or "its protocol, what is kept or the analyses changed"


def stale_inputs(manifest: dict) -> list[tuple[int, str]]:
    """(index, what changed) of the manifest's points whose input files' bytes, or the artmouth and model
    versions, differ now from when they were planned (their results are stale until a rerun)."""
    now = versions()
    recorded = manifest.get("versions")
    differ = [f"{k} version {recorded.get(k)} -> {v}" for k, v in now.items()
              if isinstance(recorded, dict) and recorded.get(k) != v]
    digests: dict[str, str | None] = {}
    out = []
    for e in manifest.get("points", []):
        changed = list(differ)
        for role, info in (e.get("inputs") or {}).items():
            path = str(info.get("path"))
            if path not in digests:
                try:
                    digests[path] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
                except OSError:
                    digests[path] = None
            if digests[path] != info.get("sha256"):
                changed.append(f"{role} file {path} " + ("changed" if digests[path] else "is gone"))
        if changed:
            out.append((int(e["index"]), ", ".join(changed)))
    return out


def point_records(out_dir: Path) -> list[dict]:
    """Every readable point result in ``out_dir/points`` (each with its file's ``_mtime_ns``), oldest first."""
    folder = Path(out_dir) / "points"
    out = []
    for f in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        rec = read_result(out_dir, f.stem)
        if rec is not None:
            rec["_mtime_ns"] = f.stat().st_mtime_ns
            out.append(rec)
    return sorted(out, key=lambda r: r["_mtime_ns"])


def repair(out_dir: Path) -> tuple[int, str]:
    """Rebuild a missing or damaged manifest from the point files (the newest file's campaign; per point
    index the newest result); returns (points listed, campaign name). An intact manifest is left alone
    (0 points)."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise ArtmouthError(f"{out_dir}: no such campaign directory")
    try:
        read_manifest(out_dir)
        return 0, ""
    except ArtmouthError:
        pass
    records = [r for r in point_records(out_dir) if isinstance(r.get("campaign"), dict)
               and isinstance(r.get("entry"), dict)]
    if not records:
        raise ArtmouthError(f"{out_dir}: the manifest {MANIFEST} is missing or damaged and no point file says "
                            "which campaign this is: rerun the campaign into it (artmouth campaign run FILE -o DIR)")
    header = records[-1]["campaign"]
    entries: dict[int, dict] = {}
    for r in records:  # oldest first: the newest result of each point wins
        if r["campaign"] == header:
            entries[int(r["entry"]["index"])] = r["entry"]
    _write_manifest(out_dir, {**header, "points": [entries[k] for k in sorted(entries)]})
    write_table(out_dir)
    return len(entries), str(header.get("name"))


def read_manifest(out_dir: Path) -> dict:
    path = Path(out_dir) / MANIFEST
    if not Path(out_dir).is_dir():
        raise ArtmouthError(f"{out_dir}: no such campaign directory")
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ArtmouthError(f"{out_dir}: not a campaign directory ({MANIFEST} missing)") from None
    except (OSError, ValueError) as exc:
        raise ArtmouthError(f"{path}: unreadable campaign manifest ({exc})") from None


def read_result(out_dir: Path, hash_: str) -> dict | None:
    """A point's result record, or None when it is absent or damaged."""
    try:
        rec = json.loads(result_path(out_dir, hash_).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("format") != POINT_FORMAT or rec.get("hash") != hash_ \
            or rec.get("status") not in ("done", "failed") or not isinstance(rec.get("quantities"), list):
        return None
    return rec


def verify_point(out_dir: Path, point: Point, keep: str) -> tuple[str, str]:
    """(state, why) of a point's files: ``done`` (a valid result, and its complete MCAP when MCAP files are
    kept), ``failed``, ``missing`` (never run) or ``damaged`` (a result that does not read back, or a
    missing or incomplete MCAP)."""
    path = result_path(out_dir, point.hash)
    if not path.exists():
        return "missing", ""
    rec = read_result(out_dir, point.hash)
    if rec is None:
        return "damaged", f"its result file {path.name} does not read back"
    if rec["status"] != "done":
        return "failed", rec.get("reason", "")
    if keep == "mcap":
        from artmouth.errors import InputFileError
        from artmouth.io.reader import check_mcap

        try:
            size = check_mcap(mcap_path(out_dir, point.hash))
        except InputFileError as exc:
            return "damaged", f"its MCAP fails the integrity check ({exc})"
        said = (rec.get("run") or {}).get("size_bytes")
        if size != said:
            return "damaged", f"its MCAP holds {size} bytes, its result file says {said}"
    return "done", ""


def is_done(out_dir: Path, point: Point, keep: str) -> bool:
    """The point has a valid ``done`` result (and its complete MCAP when MCAP files are kept)."""
    return verify_point(out_dir, point, keep)[0] == "done"


def clear_point(out_dir: Path, point: Point) -> None:
    """Remove what a damaged or failed point left (its result, MCAP and partial files)."""
    for p in (result_path(out_dir, point.hash), mcap_path(out_dir, point.hash)):
        p.unlink(missing_ok=True)
    remove_leftovers(out_dir, point)


def remove_leftovers(out_dir: Path, point: Point) -> None:
    """Remove the files attempts that died left for ``point`` (``<hash>.<attempt>.mcap`` and partial or
    temporary files); the point's own result and MCAP stay."""
    folder = Path(out_dir) / "points"
    if not folder.is_dir():
        return
    own = {result_path(out_dir, point.hash).name, mcap_path(out_dir, point.hash).name}
    for p in folder.glob(f"{point.hash}.*"):
        if p.name not in own and p.name.endswith((".partial", ".tmp", ".mcap")):
            p.unlink(missing_ok=True)


def table(out_dir: Path, manifest: dict | None = None):
    """The tidy table (pandas): one row per point and quantity (value, uncertainty, unit); a failed or
    missing point is one row with its status and reason and no quantity."""
    import pandas as pd

    manifest = manifest or read_manifest(out_dir)
    axes = manifest["axes"]
    rows = []
    for p in manifest["points"]:
        rec = read_result(Path(out_dir), p["hash"])
        base = {"point": p["index"], "hash": p["hash"]}
        base.update({a: _cell(p["values"].get(a)) for a in axes})
        for d, r in (p.get("rates_pa_s") or {}).items():
            base[f"ramp_rate_{d}_pa_s"] = r
        base["interlocks"] = bool(p.get("interlocks", True))
        if rec is None:
            rows.append({**base, "status": "missing", "reason": "not run yet", "quantity": None,
                         "value": math.nan, "uncertainty": math.nan, "unit": None})
            continue
        base.update(status=rec["status"], reason=rec.get("reason", ""))
        if not rec["quantities"]:
            rows.append({**base, "quantity": None, "value": math.nan, "uncertainty": math.nan, "unit": None})
        for q in rec["quantities"]:
            rows.append({**base, **q})
    return pd.DataFrame(rows)


def _cell(v):
    """An axis value as a table cell (lists and mappings as JSON text)."""
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def write_table(out_dir: Path, manifest: dict | None = None) -> Path:
    """Write ``results.parquet`` (atomically) and return its path."""
    df = table(out_dir, manifest)
    path = Path(out_dir) / TABLE
    tmp = path.with_name(TABLE + ".tmp")
    for col in df.columns:  # one type per column for Parquet: mixed axis values become text
        if df[col].dtype == object and df[col].map(type).nunique() > 1:
            df[col] = df[col].map(lambda v: None if v is None else str(v))
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)
    return path
