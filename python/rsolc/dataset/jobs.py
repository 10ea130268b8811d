"""Writing and reading simulated datasets (HDF5; docs/formats.md).

A run is split into shards of consecutive curves. Each shard is written to
``OUTPUT.parts/`` atomically when it is complete, so an interrupted run
keeps its finished shards and the same command resumes; the final file is
assembled from the shards and published by an atomic rename. Shards run in
local worker processes or on a dask.distributed cluster; the curves do not
depend on which.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from rsolc._version import __version__
from rsolc.attitude.maneuvers import CLASS_NAMES
from rsolc.dataset import parts as parts_folder
from rsolc.dataset.block import simulate_block
from rsolc.dataset.checks import MAX_CURVES, MAX_SAMPLES
from rsolc.dataset.draws import SimulationConfig, stratified_split, usable_passes
from rsolc.dataset.store import write_dataset_attrs
from rsolc.errors import InputError
from rsolc.fileio import atomic_output, check_new_output, sha256_file
from rsolc.reading import LIMITS, read_text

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
    from rsolc.recordings.utc import parse_utc

    try:
        return parse_utc(text).timestamp()
    except ValueError:
        raise InputError(
            f"{option} {text!r}: expected an ISO-8601 UTC time, e.g. 2015-06-01T00:00:00Z"
        ) from None


def input_files(
    *,
    tle: str | None = None,
    site: str | None = None,
    telescope: str | None = None,
    mesh: str | None = None,
    materials: str | None = None,
) -> dict[str, Path]:
    """The files a simulation reads: those given, the shipped defaults for the rest.

    Returns
    -------
    dict
        ``tle``, ``site``, ``telescope``, ``mesh``, ``materials`` -> path.
    """
    from rsolc.paths import (
        DEFAULT_MATERIALS,
        DEFAULT_MESH,
        DEFAULT_SITE,
        DEFAULT_TELESCOPE,
        DEFAULT_TLE,
        data_path,
    )

    given = {
        "tle": (tle, DEFAULT_TLE),
        "site": (site, DEFAULT_SITE),
        "telescope": (telescope, DEFAULT_TELESCOPE),
        "mesh": (mesh, DEFAULT_MESH),
        "materials": (materials, DEFAULT_MATERIALS),
    }
    return {k: Path(p) if p else data_path(default) for k, (p, default) in given.items()}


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
    from rsolc.geometry.catalog import read_tle_bytes
    from rsolc.radiometry.profiles import load_site, load_telescope
    from rsolc.reflectance.materials import load_material_table
    from rsolc.reflectance.satellite import load_satellite

    paths = input_files(tle=tle, site=site, telescope=telescope, mesh=mesh, materials=materials)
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
    raw = read_tle_bytes(paths["tle"])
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
        # The checksum is on disk before the shard is: a shard without one is damaged.
        parts_folder.write_checksum(Path(path), sha256_file(tmp))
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
    say: Callable[[str], None] | None = None,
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
    say : callable, optional
        Receives notes (a damaged shard or job file found and recomputed);
        default: one ``rsolc: note: ...`` line on stderr.

    Raises
    ------
    InputError
        The output exists (without ``overwrite``), its directory is missing,
        another run writes the same output (``OUTPUT.parts/lock``), or a
        limit of :mod:`rsolc.dataset.checks` is exceeded.

    Notes
    -----
    The run holds ``OUTPUT.parts/lock`` (flock) throughout, so one output has
    one writer; on resume, temporary files of a killed run are removed and
    shards whose SHA-256 does not match are computed again
    (:mod:`rsolc.dataset.parts`). A run that fails leaves only its finished
    shards with ``job.json`` (and, after an error, says so through ``say``),
    or, with none finished, no ``OUTPUT.parts`` at all. Worker processes die with this process
    (Linux: ``PR_SET_PDEATHSIG``); Ctrl-C or SIGTERM stops them at once.
    """
    out = Path(output)
    check_new_output(out, overwrite)
    if not out.parent.is_dir():
        raise InputError("output directory does not exist", path=out.parent)
    _check_size(cfg)
    if cfg.effects:
        from rsolc.physics.registry import check_applicable

        check_applicable(cfg.effects, _load(inputs)["model"])
    note = say if say is not None else _note
    plan = RunPlan(out, parts_folder.parts_dir(out), shard_size)
    digest = inputs.digest()
    job = {
        "format": FORMAT_VERSION,
        "config": json.loads(cfg.to_json()),
        "inputs": digest,
        "shard_size": shard_size,
        "rsolc": __version__,
    }
    shards = plan.shards(cfg.n_curves)
    with parts_folder.output_lock(out):
        check_new_output(out, overwrite)  # again: a run may have finished while we waited
        try:
            parts_folder.remove_stale_temporaries(out, plan.parts)
            parts_folder.open_parts(plan.parts, job, note)
            parts_folder.verify_shards([p for _, _, p in shards], note)
            _drop_unreadable_shards(shards, note)
            todo = [s for s in shards if not s[2].exists()]
            done = cfg.n_curves - sum(c for _, c, _ in todo)
            if on_progress and done:
                on_progress(done)
            _run(cfg.to_json(), inputs, todo, workers, scheduler, on_progress)
            _assemble(plan, shards, cfg, inputs, digest)
        except BaseException as exc:
            _after_failure(plan, job, shards, note if isinstance(exc, Exception) else None)
            raise
        parts_folder.clear_parts(plan.parts)
    return out


def _after_failure(
    plan: RunPlan,
    job: dict[str, Any],
    shards: list[tuple[int, int, Path]],
    note: Callable[[str], None] | None,
) -> None:
    """A run failed (an error, or ``note`` None: interrupted): keep only what rerunning
    it needs (:func:`rsolc.dataset.parts.settle_failed_run`) and, after an error, say
    what is kept. Never raises over the failure."""
    try:
        kept = parts_folder.settle_failed_run(
            plan.output, plan.parts, job, [p for _, _, p in shards]
        )
    except OSError:
        return
    if kept and note is not None:
        note(
            f"{plan.parts}/ kept ({kept} of {len(shards)} shards finished): "
            "run the same command again to resume from them"
        )


def _note(message: str) -> None:
    print(f"rsolc: note: {message}", file=sys.stderr)


def _check_size(cfg: SimulationConfig) -> None:
    """Refuse a dataset rsolc could not read back (rsolc.dataset.checks' limits)."""
    if cfg.n_curves > MAX_CURVES:
        raise InputError(f"at most {MAX_CURVES} curves per dataset, got {cfg.n_curves}")
    if not 2 <= cfg.n_samples <= MAX_SAMPLES:
        raise InputError(
            f"a curve needs 2 to {MAX_SAMPLES} samples (duration x rate), got {cfg.n_samples}"
        )


def _run(
    cfg_json: str,
    inputs: JobInputs,
    todo: list[tuple[int, int, Path]],
    workers: int,
    scheduler: str | None,
    on_progress: Callable[[int], None] | None,
) -> None:
    """Compute the shards ``todo``: on a dask scheduler, in worker processes or here."""
    if scheduler is not None:
        _run_dask(scheduler, cfg_json, inputs, todo, on_progress)
    elif workers > 1 and todo:
        _run_pool(workers, cfg_json, inputs, todo, on_progress)
    else:
        for f, c, p in todo:
            run_shard(cfg_json, inputs, f, c, str(p), 0)
            if on_progress:
                on_progress(c)


#: prctl(2) option: the signal a process gets when its parent dies (Linux).
PR_SET_PDEATHSIG = 1


def _worker_init(parent: int) -> None:
    """Initializer of a worker process: it dies with its parent, and leaves Ctrl-C to it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the workers
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked child inherits the parent's
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


class _Terminated(SystemExit):
    """SIGTERM received while worker processes run (exit status 128 + 15)."""


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    """While the block runs, SIGTERM raises :class:`_Terminated` (in the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise _Terminated(128 + signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _stop_pool(pool: ProcessPoolExecutor, futures: dict[Future[str], int]) -> None:
    """Stop at once: drop the queued shards and end the running ones (their temporary
    files are removed on resume; finished shards stay on disk)."""
    for fut in futures:
        fut.cancel()
    # No public way to end running tasks before Python 3.14 (terminate_workers).
    processes = dict(getattr(pool, "_processes", None) or {})
    for process in processes.values():
        with contextlib.suppress(OSError, AttributeError, ValueError):
            process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def _run_pool(
    workers: int,
    cfg_json: str,
    inputs: JobInputs,
    todo: list[tuple[int, int, Path]],
    on_progress: Callable[[int], None] | None,
) -> None:
    from concurrent.futures import as_completed

    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(todo)), initializer=_worker_init, initargs=(os.getpid(),)
    )
    futures: dict[Future[str], int] = {}
    try:
        with _sigterm_raises():
            for f, c, p in todo:
                futures[pool.submit(run_shard, cfg_json, inputs, f, c, str(p), 1)] = c
            for fut in as_completed(futures):
                fut.result()
                if on_progress:
                    on_progress(futures[fut])
    except BaseException:
        # Stop promptly (Ctrl-C, SIGTERM, an error): queued shards are dropped;
        # the finished ones stay on disk for the rerun.
        _stop_pool(pool, futures)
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
    layout = _shard_layout(shards[0][2], shards[0][0], shards[0][1])
    with atomic_output(plan.output, overwrite=True) as tmp, h5py.File(tmp, "w") as out:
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
            _copy_shard(out, path, f0, count, layout)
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


_Layout = dict[str, tuple[np.dtype[Any], tuple[int, ...]]]


def _shard_layout(path: Path, first: int, count: int) -> _Layout:
    """Name, dtype and per-curve shape of every array of a shard (read through
    rsolc.hdf5: no links, external storage or oversized declarations)."""
    from rsolc.hdf5 import NUMERIC, open_hdf5

    with open_hdf5(path, what="shard") as h:
        if (h.attr("first", None), h.attr("count", None)) != (first, count):
            raise h.error(f"is not the shard of curves {first}..{first + count - 1}")
        h.dataset("counts", ndim=2)
        h.dataset("labels", ndim=1)
        layout: _Layout = {}
        for name in sorted(h.datasets):
            ds = h.dataset(name, kinds=NUMERIC + "S")
            if len(ds.shape) < 1 or ds.shape[0] != count:
                raise h.error(f"has shape {ds.shape}; expected {count} curves", name)
            layout[name] = (ds.dtype, tuple(int(x) for x in ds.shape[1:]))
    return layout


def _drop_unreadable_shards(
    shards: list[tuple[int, int, Path]], say: Callable[[str], None]
) -> None:
    """Remove (to compute again) a shard on disk that its checksum matches but that
    rsolc.hdf5 refuses or whose layout is not a shard's."""
    for first, count, path in shards:
        if not path.exists():
            continue
        try:
            _shard_layout(path, first, count)
        except InputError as exc:
            say(f"{path} is unusable ({exc.message}): computing it again")
            path.unlink()
            parts_folder.checksum_path(path).unlink(missing_ok=True)


def _copy_shard(out: Any, path: Path, first: int, count: int, layout: _Layout) -> None:
    """Curves ``first .. first + count - 1`` from a shard into the assembled file."""
    from rsolc.hdf5 import open_hdf5

    with open_hdf5(path, what="shard") as h:
        if (h.attr("first", None), h.attr("count", None)) != (first, count):
            raise h.error(f"is not the shard of curves {first}..{first + count - 1}")
        if sorted(h.datasets) != list(layout):
            raise h.error("holds other arrays than the first shard")
        for name, (dtype, tail) in layout.items():
            values = h.read(name, kinds=dtype.kind, shape=(count, *tail))
            if dtype.kind != "S" and values.dtype != dtype:
                raise h.error(f"has type {values.dtype}; expected {dtype}", name)
            out[name][first : first + count] = values


def _profiles(inputs: JobInputs) -> dict[str, Any]:
    """The profiles' contents, so that the file explains itself."""
    return {
        k: read_text(getattr(inputs, k), LIMITS["toml"], what=f"{k} profile")
        for k in ("materials", "telescope", "site")
    }


__all__ = ["JobInputs", "input_files", "prepare_job", "run_shard", "simulate_dataset"]
