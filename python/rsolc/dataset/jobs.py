"""Writing and reading simulated datasets (HDF5; docs/formats.md).

A run is split into shards of consecutive curves. Each shard is written to
``OUTPUT.parts/`` atomically when it is complete, so an interrupted run
keeps its finished shards and the same command resumes; the final file is
assembled from the shards and published by an atomic rename. Shards run in
local worker processes or on a dask.distributed cluster; the curves do not
depend on which.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from rsolc._version import __version__
from rsolc.attitude.maneuvers import CLASS_NAMES
from rsolc.dataset.block import simulate_block
from rsolc.dataset.draws import SimulationConfig, stratified_split, usable_passes
from rsolc.dataset.store import _datasets, write_dataset_attrs
from rsolc.errors import InputError
from rsolc.fileio import atomic_output, check_new_output, sha256_file

FORMAT_VERSION = 1


@dataclass(frozen=True)
class JobInputs:
    """Files that, with the configuration, determine a dataset."""

    passes: str  # pass catalogue (HDF5 written by rsolc.geometry.pass_search)
    mesh: str
    materials: str
    telescope: str
    site: str
    tle: str

    def digest(self) -> dict[str, str]:
        """SHA-256 of each input file."""
        return {k: sha256_file(Path(v)) for k, v in self.__dict__.items()}


def _iso_to_unix(text: str | None, option: str) -> float | None:
    if text is None:
        return None
    from rsolc.dataset.recording import parse_utc

    try:
        return parse_utc(text).timestamp()
    except ValueError:
        raise InputError(
            f"{option} {text!r}: expected an ISO-8601 UTC time, e.g. 2015-06-01T00:00:00Z"
        ) from None


def prepare_job(
    *,
    tle: str | None = None,
    site: str | None = None,
    telescope: str | None = None,
    mesh: str | None = None,
    materials: str | None = None,
    min_elevation_deg: float = 30.0,
    max_sun_altitude_deg: float = -12.0,
    start: str | None = None,
    end: str | None = None,
    cache_dir: str | None = None,
    say: Callable[[str], None] = lambda _: None,
) -> JobInputs:
    """Check every input, find (or load the cached) passes, and name the files of a job.

    ``None`` takes the shipped default for each file. Profiles and the mesh
    are loaded here, so that a bad input fails before any work.
    """
    from rsolc.geometry.cache import cache_key, cached_passes, default_cache_dir
    from rsolc.paths import (
        DEFAULT_MATERIALS,
        DEFAULT_MESH,
        DEFAULT_SITE,
        DEFAULT_TELESCOPE,
        DEFAULT_TLE,
        data_path,
    )
    from rsolc.radiometry.profiles import load_site, load_telescope
    from rsolc.reflectance.materials import load_material_table
    from rsolc.reflectance.satellite import load_satellite

    paths = {
        "tle": Path(tle) if tle else data_path(DEFAULT_TLE),
        "site": Path(site) if site else data_path(DEFAULT_SITE),
        "telescope": Path(telescope) if telescope else data_path(DEFAULT_TELESCOPE),
        "mesh": Path(mesh) if mesh else data_path(DEFAULT_MESH),
        "materials": Path(materials) if materials else data_path(DEFAULT_MATERIALS),
    }
    site_profile = load_site(paths["site"])
    load_telescope(paths["telescope"])
    load_satellite(paths["mesh"], load_material_table(paths["materials"]))
    kw: dict[str, Any] = {
        "min_elevation_deg": min_elevation_deg,
        "max_sun_altitude_deg": max_sun_altitude_deg,
    }
    start_unix, end_unix = _iso_to_unix(start, "--start"), _iso_to_unix(end, "--end")
    if start_unix is not None:
        kw["start_unix"] = start_unix
    if end_unix is not None:
        kw["end_unix"] = end_unix
    directory = Path(cache_dir).expanduser() if cache_dir else default_cache_dir()
    raw = paths["tle"].read_bytes() if paths["tle"].is_file() else b""
    target = directory / f"passes-{cache_key(raw, site_profile, kw)}.h5"
    if not target.is_file():
        say(
            f"finding passes in {paths['tle'].name} over {site_profile.name} "
            "(once; cached for later runs) ..."
        )
    catalog = cached_passes(paths["tle"], site_profile, cache_dir=directory, **kw)
    say(f"{catalog.n_passes} passes ({target})")
    return JobInputs(passes=str(target), **{k: str(v.resolve()) for k, v in paths.items()})


# Per-process state for worker processes: inputs loaded once per process.
_STATE: dict[str, Any] = {}


def _load(inputs: JobInputs) -> dict[str, Any]:
    key = json.dumps(inputs.__dict__, sort_keys=True)
    if _STATE.get("key") != key:
        from rsolc.geometry.catalog import PassCatalog
        from rsolc.radiometry.profiles import load_site, load_telescope
        from rsolc.reflectance.materials import load_material_table
        from rsolc.reflectance.satellite import load_satellite

        catalog = PassCatalog.load(inputs.passes)
        _STATE.clear()
        _STATE.update(
            key=key,
            catalog=catalog,
            model=load_satellite(inputs.mesh, load_material_table(inputs.materials)),
            telescope=load_telescope(inputs.telescope),
            site=load_site(inputs.site),
        )
    return _STATE


def run_shard(
    cfg_json: str, inputs: JobInputs, first: int, count: int, path: str, threads: int
) -> str:
    """Simulate one shard and write it atomically to ``path`` (a worker task)."""
    cfg = SimulationConfig.from_json(cfg_json)
    state = _load(inputs)
    if "usable" not in state:
        state["usable"] = usable_passes(state["catalog"], cfg.duration_s)
    block = simulate_block(
        first,
        count,
        cfg,
        state["catalog"],
        state["model"],
        state["telescope"],
        state["site"],
        threads=threads,
        usable=state["usable"],
    )
    with atomic_output(path) as tmp:
        _write_arrays(tmp, block, attrs={"first": first, "count": count})
    return path


def _write_arrays(path: Path, arrays: dict[str, Any], attrs: dict[str, Any]) -> None:
    import h5py

    with h5py.File(path, "w") as f:
        for k, v in attrs.items():
            f.attrs[k] = v
        for name, value in arrays.items():
            if value.dtype == object:
                f.create_dataset(name, data=value.astype("S"))
            else:
                f.create_dataset(name, data=value)


@dataclass(frozen=True)
class RunPlan:
    """Where a run writes: the output and its shard directory."""

    output: Path
    parts: Path
    shard_size: int

    def shards(self, n: int) -> list[tuple[int, int, Path]]:
        """(first, count, path) of every shard."""
        return [
            (s, min(self.shard_size, n - s), self.parts / f"shard-{s:08d}.h5")
            for s in range(0, n, self.shard_size)
        ]


def _open_parts(plan: RunPlan, job: dict[str, Any]) -> None:
    """Create the shard directory, or keep it for resuming if its ``job.json``
    describes this job (else empty it), and write ``job.json``."""
    plan.parts.mkdir(exist_ok=True)
    job_file = plan.parts / "job.json"
    if job_file.exists():
        previous = json.loads(job_file.read_text(encoding="utf-8"))
        if previous != job:
            # Another job's leftovers: its shards would not match this run.
            shutil.rmtree(plan.parts)
            plan.parts.mkdir()
    if not job_file.exists():
        with atomic_output(job_file) as tmp:
            tmp.write_text(json.dumps(job, indent=2), encoding="utf-8")


def simulate_dataset(
    cfg: SimulationConfig,
    inputs: JobInputs,
    output: str | Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    overwrite: bool = False,
    shard_size: int = 250,
    on_progress: Callable[[int], None] | None = None,
) -> Path:
    """Simulate a whole dataset into ``output`` (HDF5), resumably.

    Parameters
    ----------
    cfg : SimulationConfig
    inputs : JobInputs
    output : path
        The dataset file; refused if it exists unless ``overwrite``.
    workers : int
        Local worker processes (1: in this process).
    scheduler : str, optional
        Address of a running dask.distributed scheduler; shards run there.
    shard_size : int
        Curves per shard (the unit of resumption).
    on_progress : callable, optional
        Called with the number of curves finished since the last call.
    """
    out = Path(output)
    check_new_output(out, overwrite)
    if not out.parent.is_dir():
        raise InputError("output directory does not exist", path=out.parent)
    plan = RunPlan(out, out.with_name(out.name + ".parts"), shard_size)
    digest = inputs.digest()
    job = {
        "format": FORMAT_VERSION,
        "config": json.loads(cfg.to_json()),
        "inputs": digest,
        "shard_size": shard_size,
        "rsolc": __version__,
    }
    _open_parts(plan, job)
    shards = plan.shards(cfg.n_curves)
    todo = [s for s in shards if not s[2].exists()]
    done = cfg.n_curves - sum(c for _, c, _ in todo)
    if on_progress and done:
        on_progress(done)
    cfg_json = cfg.to_json()
    if scheduler is not None:
        _run_dask(scheduler, cfg_json, inputs, todo, on_progress)
    elif workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {
                pool.submit(run_shard, cfg_json, inputs, f, c, str(p), 1): c for f, c, p in todo
            }
            from concurrent.futures import as_completed

            for fut in as_completed(futures):
                fut.result()
                if on_progress:
                    on_progress(futures[fut])
    else:
        for f, c, p in todo:
            run_shard(cfg_json, inputs, f, c, str(p), 0)
            if on_progress:
                on_progress(c)
    _assemble(plan, shards, cfg, inputs, digest)
    shutil.rmtree(plan.parts)
    return out


def _run_pool(
    workers: int,
    cfg_json: str,
    inputs: JobInputs,
    todo: list[tuple[int, int, Path]],
    on_progress: Callable[[int], None] | None,
) -> None:
    from concurrent.futures import as_completed

    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        futures = {pool.submit(run_shard, cfg_json, inputs, f, c, str(p), 1): c for f, c, p in todo}
        for fut in as_completed(futures):
            fut.result()
            if on_progress:
                on_progress(futures[fut])
    except BaseException:
        # Stop promptly (Ctrl-C, an error): queued shards are dropped; the
        # finished ones stay on disk for the rerun.
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_dask(
    address: str,
    cfg_json: str,
    inputs: JobInputs,
    todo: list[tuple[int, int, Path]],
    on_progress: Callable[[int], None] | None,
) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - a dependency
        raise InputError(f"--scheduler needs dask.distributed: {exc}") from None
    try:
        client = Client(address, timeout="10s")  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError) as exc:
        raise InputError(f"cannot reach the dask scheduler at {address}: {exc}") from None
    with client:
        futures = [
            client.submit(run_shard, cfg_json, inputs, f, c, str(p), 1, pure=False)
            for f, c, p in todo
        ]
        counts = {fut.key: c for fut, (_, c, _) in zip(futures, todo, strict=True)}
        for fut in as_completed(futures):  # type: ignore[no-untyped-call]
            fut.result()
            if on_progress:
                on_progress(counts[fut.key])


def _assemble(
    plan: RunPlan,
    shards: list[tuple[int, int, Path]],
    cfg: SimulationConfig,
    inputs: JobInputs,
    digest: dict[str, str],
) -> None:
    import h5py

    n, n_t = cfg.n_curves, cfg.n_samples
    with atomic_output(plan.output, overwrite=True) as tmp, h5py.File(tmp, "w") as out:
        with h5py.File(shards[0][2], "r") as first:
            layout = {name: (ds.dtype, ds.shape[1:]) for name, ds in _datasets(first)}
        for name, (dtype, tail) in layout.items():
            shape = (n, *tail)
            chunks = (min(n, 256), *tail) if name.startswith("series/") else None
            out.create_dataset(
                name,
                shape=shape,
                dtype=dtype,
                chunks=chunks,
                compression="lzf" if name.startswith("series/") else None,
            )
        for f0, count, path in shards:
            with h5py.File(path, "r") as part:
                for name, ds in _datasets(part):
                    out[name][f0 : f0 + count] = ds[...]
        labels = out["labels"][...]
        out.create_dataset("split", data=stratified_split(labels, cfg.seed, cfg.test_fraction))
        out.create_dataset("time_s", data=np.arange(n_t) / cfg.rate_hz)
        write_dataset_attrs(
            out,
            cfg,
            {
                "format": "rsolc-dataset",
                "format_version": FORMAT_VERSION,
                "rsolc_version": __version__,
                "class_names": np.array(CLASS_NAMES, dtype="S"),
                "inputs": json.dumps(inputs.__dict__),
                "input_sha256": json.dumps(digest),
                "profiles": json.dumps(_profiles(inputs)),
                "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "split_codes": "0 = train, 1 = test (stratified by class)",
            },
        )


def _profiles(inputs: JobInputs) -> dict[str, Any]:
    """The profiles' contents, so that the file explains itself."""
    return {
        k: Path(getattr(inputs, k)).read_text(encoding="utf-8")
        for k in ("materials", "telescope", "site")
    }


__all__ = ["JobInputs", "run_shard", "simulate_dataset"]
