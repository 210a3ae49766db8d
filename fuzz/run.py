"""Run every atheris harness in this folder for a bounded time and record what each did.

    python fuzz/run.py                      # 60 s per harness, one at a time
    python fuzz/run.py --seconds 10 --jobs 2 carmen scip
    python fuzz/run.py --runs 5000          # a number of inputs instead of a time
    python fuzz/run.py --merge scip         # rerun one harness, keep the others' rows
    python fuzz/run.py --markdown-only      # rewrite results.md from results.json

For each harness ``fuzz_<name>.py`` it writes the seed corpus (seeknav's writers, and the first
lines of the shared data files where the folder is there) to ``fuzz/work/<name>/seeds``, runs
the harness as a subprocess under libFuzzer with a fresh corpus folder ``fuzz/work/<name>/corpus``
(``--keep-corpus`` goes on from the last run's), a per-input timeout (a hang is a crash) and an
RSS limit (unbounded memory is a crash), parses libFuzzer's output and writes
``fuzz/results.json`` and ``fuzz/results.md``: inputs tried, the coverage (``cov``: instrumented
Python edges of seeknav; ``ft``: libFuzzer's features) at the start (the seeds) and at the end,
the corpus size, and the crashes with the input that caused them (``fuzz/work/<name>/crash-*``,
``timeout-*``, ``oom-*``; replay one with ``python fuzz/fuzz_<name>.py FILE``). The log of each
run is ``fuzz/work/<name>/fuzz.log``. Exit status 1 when any harness crashed.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

FUZZ_DIR = Path(__file__).resolve().parent
WORK = FUZZ_DIR / "work"

STATUS = re.compile(r"^#(\d+)\s+(INITED|NEW|REDUCE|pulse|DONE|RELOAD)\s+cov: (\d+) ft: (\d+) corp: (\d+)/(\S+)")
STAT = re.compile(r"^stat::(\w+):\s+(\d+)")
DONE = re.compile(r"^Done (\d+) runs in (\d+) second")
ARTIFACT = re.compile(r"Test unit written to (\S+)")


def harnesses() -> list[str]:
    return sorted(p.stem[len("fuzz_"):] for p in FUZZ_DIR.glob("fuzz_*.py"))


def load(name: str):
    """The harness as a plain (not instrumented) module."""
    if str(FUZZ_DIR) not in sys.path:
        sys.path.insert(0, str(FUZZ_DIR))
    return importlib.import_module(f"fuzz_{name}")


def write_seeds(name: str, folder: Path) -> int:
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    seeds = load(name).seeds()
    for key, data in seeds.items():
        (folder / key).write_bytes(data)
    return len(seeds)


def parse(log: str) -> dict:
    """What libFuzzer said: executions, coverage at start and end, corpus, crash."""
    out: dict = {"inputs_tried": None, "cov_start": None, "ft_start": None, "cov": None, "ft": None,
                 "corpus": None, "crash": None, "artifacts": []}
    for line in log.splitlines():
        if m := STATUS.match(line):
            runs, kind, cov, ft, corp = int(m[1]), m[2], int(m[3]), int(m[4]), int(m[5])
            if kind == "INITED":
                out["cov_start"], out["ft_start"] = cov, ft
            out.update(inputs_tried=runs, cov=cov, ft=ft, corpus=corp)
        elif m := STAT.match(line):
            out["stat_" + m[1]] = int(m[2])
        elif m := DONE.match(line):
            out["inputs_tried"] = int(m[1])
        elif m := ARTIFACT.search(line):
            out["artifacts"].append(m[1])
    if "stat_number_of_executed_units" in out:  # the exact count, also after a crash
        out["inputs_tried"] = out["stat_number_of_executed_units"]
    crash = None
    if "Uncaught Python exception" in log:
        tail = log.split("Uncaught Python exception", 1)[1].splitlines()
        exc = next((l for l in tail if re.match(r"^\w[\w.]*(Error|Exception|Exit)\b|^\w+: ", l)), None)
        crash = "exception: " + (exc or "?").strip()
    elif "ERROR: libFuzzer: timeout" in log or "ALARM: working on the last Unit" in log:
        crash = "timeout (hang)"
    elif "ERROR: libFuzzer: out-of-memory" in log:
        crash = "out of memory"
    elif "ERROR: libFuzzer: deadly signal" in log:
        crash = "deadly signal"
    elif "ERROR: libFuzzer" in log:
        crash = re.search(r"ERROR: libFuzzer: (.*)", log)[1]
    out["crash"] = crash
    return out


def run_one(name: str, args: argparse.Namespace) -> dict:
    folder = WORK / name
    folder.mkdir(parents=True, exist_ok=True)
    seeds = folder / "seeds"
    corpus = folder / "corpus"
    n_seeds = write_seeds(name, seeds)
    if not args.keep_corpus:
        shutil.rmtree(corpus, ignore_errors=True)
    corpus.mkdir(exist_ok=True)
    for old in folder.glob("*-*"):
        if old.name.split("-", 1)[0] in ("crash", "timeout", "oom", "leak", "slow"):
            old.unlink()
    scratch = Path("/dev/shm" if os.access("/dev/shm", os.W_OK) else folder) / f"seeknav-fuzz-{name}-{os.getpid()}"
    flags = [f"-timeout={args.timeout}", f"-rss_limit_mb={args.rss_limit_mb}", "-print_final_stats=1",
             f"-artifact_prefix={folder}/", f"-seed={args.seed}"]
    flags.append(f"-runs={args.runs}" if args.runs else f"-max_total_time={args.seconds}")
    cmd = [sys.executable, str(FUZZ_DIR / f"fuzz_{name}.py"), *flags, str(corpus), str(seeds)]
    env = dict(os.environ, SEEKNAV_FUZZ_SCRATCH=str(scratch), PYTHONHASHSEED="0")
    start = time.monotonic()
    limit = (args.seconds if not args.runs else 3600) + 120 + args.timeout
    try:
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, timeout=limit,
                              cwd=folder, check=False)
        log, rc = proc.stdout.decode("utf-8", "replace"), proc.returncode
    except subprocess.TimeoutExpired as exc:
        log, rc = (exc.stdout or b"").decode("utf-8", "replace") + "\nrun.py: ERROR: libFuzzer: killed", -9
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    wall = time.monotonic() - start
    kept = "\n".join(l for l in log.splitlines() if not l.startswith("INFO: Instrumenting"))
    (folder / "fuzz.log").write_text(kept + "\n")
    result = {"harness": name, "file": f"fuzz/fuzz_{name}.py", "seeds": n_seeds, "rc": rc,
              "wall_s": round(wall, 1), "instrumented_modules": log.count("INFO: Instrumenting "), **parse(log)}
    result["artifacts"] = [str(Path(a).relative_to(FUZZ_DIR.parent)) if Path(a).is_absolute() and
                           Path(a).is_relative_to(FUZZ_DIR.parent) else a for a in result["artifacts"]]
    if rc != 0 and result["crash"] is None:
        result["crash"] = f"exit status {rc}"
    what = result["crash"] or "no crash"
    print(f"{name:12s} {result['inputs_tried']} inputs, cov {result['cov_start']} -> {result['cov']}, "
          f"ft {result['ft_start']} -> {result['ft']}, {what} ({wall:.0f} s)", flush=True)
    return result


def markdown(results: list[dict], meta: dict) -> str:
    budget = f"{meta['runs']} inputs" if meta["runs"] else f"{meta['seconds']} s"
    lines = [
        "# atheris fuzzing of seeknav's parsers",
        "",
        (f"Made by `python fuzz/run.py` on {meta['date']} (Python {meta['python']}, atheris {meta['atheris']}, "
         f"{meta['cpus']} CPUs, {meta['jobs']} harness(es) at a time): {budget} per harness, from the seeds, "
         f"timeout {meta['timeout']} s per input, RSS limit {meta['rss_limit_mb']} MB."),
        ("`cov` counts the instrumented Python edges of seeknav reached (numba modules and native "
         "code are not instrumented), `ft` libFuzzer's features; start = after the seeds, end = after the run."),
        *([(f"Rerun on the second date (the other rows are from the first): "
            f"{', '.join(meta['merged'])}.")] if meta.get("merged") else []),
        "",
        "| harness | parser | seeds | inputs tried | exec/s | cov start -> end | ft start -> end | corpus | crashes |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in results:
        rate = r.get("stat_average_exec_per_sec", "")
        crash = r["crash"] or "none"
        if r["artifacts"]:
            crash += " (" + ", ".join(f"`{a}`" for a in r["artifacts"]) + ")"
        lines.append(f"| `{r['file']}` | {r.get('parser', '')} | {r['seeds']} | {r['inputs_tried']} | {rate} | "
                     f"{r['cov_start']} -> {r['cov']} | {r['ft_start']} -> {r['ft']} | {r['corpus']} | {crash} |")
    total = sum(r["inputs_tried"] or 0 for r in results)
    lines += ["", f"{total} inputs in all; {sum(1 for r in results if r['crash'])} harness(es) crashed.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", help=f"harnesses (default: all of {', '.join(harnesses())})")
    ap.add_argument("--seconds", type=int, default=60, help="time per harness (libFuzzer -max_total_time)")
    ap.add_argument("--runs", type=int, default=0, help="inputs per harness instead of a time (-runs)")
    ap.add_argument("--timeout", type=int, default=10, help="seconds one input may take before it is a hang")
    ap.add_argument("--rss-limit-mb", type=int, default=2048, help="memory that counts as unbounded")
    ap.add_argument("--jobs", type=int, default=1, help="harnesses run at the same time")
    ap.add_argument("--seed", type=int, default=1, help="libFuzzer's random seed")
    ap.add_argument("--keep-corpus", action="store_true", help="go on from the last run's corpus")
    ap.add_argument("--out", type=Path, default=FUZZ_DIR, help="folder for results.json and results.md")
    ap.add_argument("--merge", action="store_true",
                    help="replace only the named harnesses' rows in an existing results.json")
    ap.add_argument("--markdown-only", action="store_true", help="only rewrite results.md from results.json")
    args = ap.parse_args(argv)
    if args.markdown_only:
        saved = json.loads((args.out / "results.json").read_text())
        for r in saved["results"]:  # the harnesses' descriptions as they are now
            r["parser"] = getattr(load(r["harness"]), "PARSER", r.get("parser", ""))
        (args.out / "results.json").write_text(json.dumps(saved, indent=2) + "\n")
        (args.out / "results.md").write_text(markdown(saved["results"], saved["meta"]))
        return 0
    try:
        import atheris  # noqa: F401
    except ImportError:
        print("run.py: atheris is not installed: pip install -e '.[fuzz]'", file=sys.stderr)
        return 2
    names = args.names or harnesses()
    unknown = sorted(set(names) - set(harnesses()))
    if unknown:
        print(f"run.py: no such harness: {', '.join(unknown)}", file=sys.stderr)
        return 2
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(lambda n: run_one(n, args), names))
    for r in results:
        module = load(r["harness"])
        r["parser"] = getattr(module, "PARSER", None) or (module.__doc__ or "").strip().splitlines()[0]
    from importlib.metadata import version

    meta = {"date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"), "python": platform.python_version(),
            "atheris": version("atheris"), "cpus": os.cpu_count(), "jobs": args.jobs, "seconds": args.seconds,
            "runs": args.runs, "timeout": args.timeout, "rss_limit_mb": args.rss_limit_mb, "seed": args.seed}
    args.out.mkdir(parents=True, exist_ok=True)
    if args.merge and (args.out / "results.json").is_file():  # keep the other harnesses' last results
        saved = json.loads((args.out / "results.json").read_text())
        fresh = {r["harness"] for r in results}
        results = sorted([r for r in saved["results"] if r["harness"] not in fresh] + results,
                         key=lambda r: r["harness"])
        meta["merged"] = sorted(fresh)
        if saved["meta"].get("jobs") != meta["jobs"]:
            meta["jobs"] = f"{saved['meta']['jobs']} ({', '.join(sorted(fresh))}: {meta['jobs']})"
        meta["date"] = f"{saved['meta']['date']} and {meta['date']}"
        for r in results:
            r["parser"] = getattr(load(r["harness"]), "PARSER", r.get("parser", ""))
    (args.out / "results.json").write_text(json.dumps({"meta": meta, "results": results}, indent=2) + "\n")
    (args.out / "results.md").write_text(markdown(results, meta))
    print(f"wrote {args.out / 'results.json'} and {args.out / 'results.md'}")
    return 1 if any(r["crash"] for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
