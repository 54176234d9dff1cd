"""Run a campaign on Dask: resumable, fault-isolating, one tidy table at the end.

Layout of the output directory::

    DIR/campaign.json          the validated configuration
    DIR/model/<hash>.json      the tower model identified once for the campaign
    DIR/cases/<hash>.json      one finished case: its parameters and metric rows
    DIR/cases/<hash>.error.json  a failed case: its parameters and the error
    DIR/cases/<hash>.nc        the case's record + estimates (save_netcdf: true)
    DIR/results.parquet        one row per case and method (finished cases only)
    DIR/status.json            {"complete": bool, "done": n, "failed": n, "state": ...,
                               "config_hash": hash of campaign.json, ...}

A case's hash covers everything that determines its result (case parameters, the
settings that affect it, the tower model, the turbine file and the towerwind
version), so a re-run skips finished cases and recomputes changed ones. A failing
case is recorded with its error and does not stop the others; ``status.json`` and
the return value say ``complete=False`` while any case is missing.
"""

from __future__ import annotations

import json
import re
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from towerwind._cache import atomic_write_bytes, atomic_write_text, content_hash
from towerwind.campaign.config import (
    CampaignConfig,
    CaseSpec,
    load_campaign,
    resolve_grid_width,
)
from towerwind.exceptions import ConfigurationError

__all__ = ["CampaignResult", "case_key", "config_hash", "run_campaign"]

# settings that change a case's result (``save_netcdf`` and scheduling do not)
_RESULT_KEYS = ("turbine", "duration", "methods", "measurement", "spinup", "dt",
                "shear_exponent", "grid_points", "grid_width", "noise")


@dataclass
class CampaignResult:
    """Outcome of :func:`run_campaign`."""

    table: pd.DataFrame
    done: int
    failed: int
    skipped: int
    total: int
    errors: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0
    out_dir: Path | None = None
    #: top-level keys in which this run's configuration differs from the folder's previous
    changed: list[str] = field(default_factory=list)
    #: distinct warnings of this run's cases: ``{"category", "message", "cases": [labels]}``
    #: (also in ``status.json``; each is re-issued once when the run ends)
    warnings: list[dict[str, Any]] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        """True only when every case of the matrix finished."""
        return self.failed == 0 and self.done + self.skipped == self.total


def _version() -> str:
    from towerwind import __version__

    return __version__


def _turbine_token(turbine: str) -> str:
    from towerwind._cache import file_digest

    p = Path(turbine)
    return file_digest(p) if p.is_file() else turbine.lower()


def case_key(spec: CaseSpec, cfg: CampaignConfig, model_hash: str) -> str:
    """Content hash identifying one case's result."""
    settings = cfg.model_dump(mode="json", include=set(_RESULT_KEYS))
    settings["turbine"] = _turbine_token(cfg.turbine)
    extra = {}
    if spec.openfast_file:
        from towerwind._cache import file_digest

        extra["file_digest"] = file_digest(spec.openfast_file)
    return content_hash({"case": spec.model_dump(mode="json"), "settings": settings,
                         "model": model_hash, "version": _version(), **extra})


def config_hash(cfg_json: dict[str, Any]) -> str:
    """Hash of a campaign configuration as written to ``campaign.json``."""
    return content_hash(cfg_json)


def _changed_keys(previous: Path, cfg_json: dict[str, Any]) -> list[str]:
    """Top-level keys in which `cfg_json` differs from the campaign.json at `previous`."""
    if not previous.is_file():
        return []
    try:
        old = json.loads(previous.read_text())
    except ValueError:
        return ["campaign.json (unreadable)"]
    keys = sorted(set(old) | set(cfg_json))
    return [k for k in keys if old.get(k) != cfg_json.get(k)]


def _write_status(out: Path, cfg_json: dict[str, Any], **status: Any) -> None:
    # the hash ties status.json (and results.parquet) to the campaign.json they describe
    status = {"complete": False, "config_hash": config_hash(cfg_json), **status}
    atomic_write_text(out / "status.json", json.dumps(status, indent=2))


def _write_table(out: Path, table: pd.DataFrame) -> None:
    buf = table.to_parquet(index=False) if len(table) else pd.DataFrame().to_parquet()
    atomic_write_bytes(out / "results.parquet", buf)


def _begin(out: Path, cfg_json: dict[str, Any], total: int) -> list[str]:
    """Claim the folder for this configuration before any work.

    A re-run with a changed configuration recomputes what changed (finished cases are
    kept by their content hash), but until it ends, the folder's status and table must
    not describe the previous configuration: they are reset here, so that a run that
    fails or is interrupted leaves an incomplete campaign, never a stale complete one.
    """
    changed = _changed_keys(out / "campaign.json", cfg_json)
    if changed:
        # rows of another configuration; this one's are rebuilt from cases/ at the end
        _write_table(out, pd.DataFrame())
    atomic_write_text(out / "campaign.json", json.dumps(cfg_json, indent=2))
    _write_status(out, cfg_json, state="running", total=total, done=0, failed=0,
                  errors={}, changed_since_previous=changed)
    return changed


def _prepare(cfg: CampaignConfig, out: Path, cfg_json: dict[str, Any], total: int,
             progress: bool) -> Path:
    """The campaign's tower model; a failure is recorded in status.json and re-raised."""
    from towerwind.campaign.cases import prepare_model

    try:
        return prepare_model(cfg, out / "model", progress=progress)
    except Exception as exc:
        # no case of this configuration can run without the model
        _write_table(out, pd.DataFrame())
        _write_status(out, cfg_json, state="failed", total=total, done=0, failed=total,
                      errors={"tower model": f"{type(exc).__name__}: {exc}"})
        raise


def _rows_from_file(p: Path) -> list[dict[str, Any]]:
    return json.loads(p.read_text())["rows"]


def run_campaign(
    config: CampaignConfig | str | Path | dict,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    case_runner: Callable[..., list[dict[str, Any]]] | None = None,
) -> CampaignResult:
    """Run every case of a campaign and write the results table.

    Parameters
    ----------
    config : CampaignConfig or path or mapping
        The campaign (validated before anything is scheduled).
    out_dir : path
        Output directory (created; finished cases in it are reused).
    scheduler : str, optional
        Address of an existing ``dask.distributed`` scheduler (``tcp://host:8786``).
    workers : int, optional
        Local worker processes of an embedded ``LocalCluster`` (default 2);
        ``0`` runs the cases serially in this process, without Dask.
    progress : bool
        Show a progress bar with cases done/failed/remaining.
    case_runner : callable, optional
        ``f(spec_dict, config_dict, model_path) -> list of row dicts``; default
        :func:`towerwind.campaign.cases.run_case` (simulate → estimate → evaluate).

    Returns
    -------
    CampaignResult
    """
    cfg = config if isinstance(config, CampaignConfig) else load_campaign(config)
    if scheduler is not None and workers is not None:
        raise ConfigurationError("give either scheduler= (an existing cluster) or workers=, "
                                 "not both")
    if workers is not None and workers < 0:
        raise ConfigurationError(f"workers must be >= 0, got {workers}")
    cfg = resolve_grid_width(cfg)
    out = Path(out_dir)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    cfg_json = cfg.model_dump(mode="json")
    specs = cfg.cases()
    changed = _begin(out, cfg_json, len(specs))
    if changed and progress:
        from rich import print as rprint

        rprint(f"note: {out} held a campaign with other {', '.join(changed)}; its status "
               "is reset and changed cases are recomputed")
    if case_runner is None:
        from towerwind.campaign.cases import run_case

        case_runner = run_case
        model_path = _prepare(cfg, out, cfg_json, len(specs), progress)
    else:
        model_path = None
    from towerwind._cache import file_digest

    model_hash = file_digest(model_path) if model_path else "none"

    keys = [case_key(s, cfg, model_hash) for s in specs]
    if len(set(keys)) != len(keys):
        raise ConfigurationError("the case matrix has duplicate cases (repeated values in "
                                 "wind_speeds, turbulence_intensities or seeds)")
    todo = [(k, s) for k, s in zip(keys, specs, strict=True)
            if not (out / "cases" / f"{k}.json").is_file()]
    skipped = len(specs) - len(todo)
    errors: dict[str, str] = {}
    t0 = time.perf_counter()

    case_warnings: dict[tuple[str, str], list[str]] = {}

    def record_ok(key: str, spec: CaseSpec,
                  result: tuple[list[dict[str, Any]], list[dict[str, Any]]]) -> None:
        rows, warns = result
        payload = {"key": key, "case": spec.model_dump(mode="json"), "rows": rows,
                   "warnings": warns}
        atomic_write_text(out / "cases" / f"{key}.json", json.dumps(payload, indent=1))
        (out / "cases" / f"{key}.error.json").unlink(missing_ok=True)
        for w in warns:
            case_warnings.setdefault((w["category"], w["message"]), []).append(spec.label())

    def record_err(key: str, spec: CaseSpec, err: str) -> None:
        errors[spec.label()] = err.strip().splitlines()[-1] if err.strip() else "error"
        payload = {"key": key, "case": spec.model_dump(mode="json"), "error": err}
        atomic_write_text(out / "cases" / f"{key}.error.json", json.dumps(payload, indent=1))

    nc_dir = str(out / "cases") if cfg.save_netcdf else None
    # the cases get the turbine loaded once, here: a deck loaded again in every worker
    # repeats its warnings there, where no filter holds (dask's threads reset them)
    from towerwind.campaign.cases import _quiet_turbine, run_case

    # a custom case_runner gets the JSON config its contract promises
    task_cfg = ({**cfg_json, "turbine": _quiet_turbine(cfg.turbine)}
                if case_runner is run_case else cfg_json)
    args = [(s.model_dump(mode="json"), task_cfg, str(model_path) if model_path else None,
             nc_dir, k) for k, s in todo]
    with _Progress(len(specs), skipped, enabled=progress) as bar:
        if workers == 0:
            for (key, spec), a in zip(todo, args, strict=True):
                try:
                    record_ok(key, spec, _call(case_runner, *a))
                    bar.advance(ok=True)
                except Exception:
                    record_err(key, spec, traceback.format_exc())
                    bar.advance(ok=False)
        else:
            try:
                _run_dask(todo, args, case_runner, scheduler, workers or 2, record_ok,
                          record_err, bar)
            except ConfigurationError as exc:  # no scheduler: no case ran
                _write_status(out, cfg_json, state="failed", total=len(specs),
                              done=skipped, failed=len(todo),
                              errors={"scheduler": str(exc)})
                raise

    rows: list[dict[str, Any]] = []
    done = 0
    for k in keys:
        p = out / "cases" / f"{k}.json"
        if p.is_file():
            done += 1
            rows.extend(_rows_from_file(p))
    table = pd.DataFrame(rows)
    failed = len(specs) - done
    warn_list = [{"category": c, "message": m, "cases": labels}
                 for (c, m), labels in case_warnings.items()]
    result = CampaignResult(table=table, done=done - skipped, failed=failed, skipped=skipped,
                            total=len(specs), errors=errors,
                            seconds=time.perf_counter() - t0, out_dir=out, changed=changed,
                            warnings=warn_list)
    _write_table(out, table)
    _write_status(out, cfg_json, complete=result.complete, state="finished",
                  total=len(specs), done=done, failed=failed, errors=errors,
                  seconds=result.seconds, changed_since_previous=changed,
                  warnings=warn_list)
    _reemit_warnings(case_warnings)
    return result


#: Distinct warnings kept per case (the rest are counted).
MAX_CASE_WARNINGS = 20
#: Distinct warnings re-issued at the end of a run (all are in status.json).
MAX_REISSUED_WARNINGS = 10

# warnings.catch_warnings swaps process-global state: two cases recording at once in
# one process (a Dask worker with several threads) would take each other's warnings
_WARNINGS_LOCK = threading.Lock()
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _call(runner: Callable, spec: dict, cfg: dict, model: str | None, nc_dir: str | None,
          key: str) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run one case; return its rows and the distinct warnings it raised.

    The warnings travel back with the result: in a Dask worker they would go to the
    worker's stderr (unformatted, or nowhere on a remote cluster). The caller's filters
    still apply ("error" fails the case, "ignore" drops); warnings they do not match are
    all recorded. Cases of one process record one at a time.
    """
    import warnings

    with _WARNINGS_LOCK, warnings.catch_warnings(record=True) as caught:
        # lowest priority: a warning no filter matches is recorded every time, not once
        # per code location (the next case would otherwise not see it)
        warnings.filterwarnings("always", append=True)
        rows = runner(spec, cfg, model, nc_dir=nc_dir, key=key)
    seen: dict[tuple[str, str], dict[str, Any]] = {}
    for w in caught:
        cat = w.category
        if issubclass(cat, (DeprecationWarning, PendingDeprecationWarning, ResourceWarning)):
            continue  # hidden by Python's default filters outside __main__: not the user's
        k = (f"{cat.__module__}.{cat.__qualname__}", str(w.message))
        if k in seen:
            seen[k]["count"] += 1
        elif len(seen) < MAX_CASE_WARNINGS:
            seen[k] = {"category": k[0], "message": k[1], "count": 1}
    return rows, list(seen.values())


def _warning_category(name: str) -> type[Warning]:
    """The class a recorded warning had, or UserWarning if it cannot be imported here."""
    import importlib

    module, _, qual = name.rpartition(".")
    try:
        obj: Any = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError, ValueError):
        return UserWarning
    return obj if isinstance(obj, type) and issubclass(obj, Warning) else UserWarning


def _reemit_warnings(by_message: dict[tuple[str, str], list[str]]) -> None:
    """Each kind of case warning once, in this process, naming how many cases raised it.

    Messages that differ only in their numbers (a scale, a case's wind) are one kind;
    at most :data:`MAX_REISSUED_WARNINGS` kinds are re-issued, status.json has them all.
    """
    import warnings

    kinds: dict[tuple[str, str], tuple[str, list[str]]] = {}
    for (category, message), labels in by_message.items():
        k = (category, _NUMBER.sub("#", message))
        kinds.setdefault(k, (message, []))[1].extend(labels)
    items = list(kinds.items())
    for (category, _), (message, labels) in items[:MAX_REISSUED_WARNINGS]:
        n = len(dict.fromkeys(labels))
        where = f"case {labels[0]}" if n == 1 else f"{n} cases, e.g. {labels[0]}"
        warnings.warn(f"{message} [{where}]", _warning_category(category), stacklevel=3)
    if len(items) > MAX_REISSUED_WARNINGS:
        warnings.warn(f"{len(items) - MAX_REISSUED_WARNINGS} more kinds of case warnings: "
                      "see 'warnings' in status.json", UserWarning, stacklevel=3)


def _run_dask(todo, args, runner, scheduler, n_workers, record_ok, record_err, bar) -> None:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=50)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=10)  # a reachable one answers in < 1 s
        except OSError as exc:
            raise ConfigurationError(f"cannot connect to the Dask scheduler {scheduler!r}: "
                                     f"{exc}") from exc
    try:
        futures = {}
        for (key, spec), a in zip(todo, args, strict=True):
            # a worker that dies is handled by the scheduler (task re-run elsewhere);
            # exceptions inside a case are deterministic, so no retries
            f = client.submit(_call, runner, *a, key=f"towerwind-case-{key}", pure=False)
            futures[f] = (key, spec)
        for f in as_completed(futures):
            key, spec = futures[f]
            try:
                result = f.result()
            except Exception:
                record_err(key, spec, traceback.format_exc())
                bar.advance(ok=False)
            else:
                record_ok(key, spec, result)
                bar.advance(ok=True)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class _Progress:
    """Rich progress bar showing done / failed / remaining cases."""

    def __init__(self, total: int, skipped: int, enabled: bool) -> None:
        self.total, self.done, self.failed, self.enabled = total, skipped, 0, enabled
        self._p = None

    def _desc(self) -> str:
        rem = self.total - self.done - self.failed
        return f"cases: {self.done} done, {self.failed} failed, {rem} remaining"

    def __enter__(self) -> _Progress:
        if self.enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._p = Progress(TextColumn("{task.description}"), BarColumn(),
                               TimeElapsedColumn(), transient=False)
            self._p.start()
            self._task = self._p.add_task(self._desc(), total=self.total, completed=self.done)
        return self

    def advance(self, ok: bool) -> None:
        if ok:
            self.done += 1
        else:
            self.failed += 1
        if self._p is not None:
            self._p.update(self._task, completed=self.done + self.failed,
                           description=self._desc())

    def __exit__(self, *exc: object) -> None:
        if self._p is not None:
            self._p.stop()
