"""Mutation testing of the physics: apply each fault of tests/mutations.toml to a temporary
copy of this checkout and run the tests that should catch it.

    python tests/mutate.py                      # every mutant against its listed tests
    python tests/mutate.py --only radau-weight  # some of them (names from mutations.toml)
    python tests/mutate.py --tests tests/test_mms.py tests/test_slab_control.py
                                                # every mutant against these tests instead
    python tests/mutate.py --list               # the mutants and their snippets' files
    python tests/mutate.py --clean              # first check the tests pass without mutants

The working tree is never touched: the checkout's files (tracked and untracked, as git lists
them) are copied to a temporary directory, the original snippet (which must occur exactly
once) is replaced there, and pytest runs in that copy with PYTHONPATH pointing at it, so
gelfem and its subprocesses (the command line, mpirun) import the mutated code. A mutant is
caught when at least one test fails; the table lists which. Exit status 1 if a mutant
survives or a listed test does not catch it. Not collected by pytest (no test_ prefix).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIST = ROOT / "tests" / "mutations.toml"


def load(path: Path = LIST) -> list[dict]:
    mutants = tomllib.loads(path.read_text())["mutant"]
    names = [m["name"] for m in mutants]
    if len(set(names)) != len(names):
        raise SystemExit(f"{path}: mutant names must be unique")
    return mutants


def copy_checkout(dest: Path) -> None:
    """The files git knows of (tracked, and untracked but not ignored) into dest."""
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout.split(b"\0")
    for f in filter(None, files):
        src = ROOT / f.decode()
        if src.is_file():
            (dest / f.decode()).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f.decode())


def apply(copy: Path, mutant: dict) -> None:
    path = copy / mutant["file"]
    text = path.read_text()
    n = text.count(mutant["original"])
    if n != 1:
        raise SystemExit(
            f"mutant {mutant['name']}: its original snippet occurs {n} times in {mutant['file']} "
            "(once expected): re-point `file` or the snippet in tests/mutations.toml"
        )
    path.write_text(text.replace(mutant["original"], mutant["mutated"]))


def run_tests(copy: Path, tests: list[str], timeout: float) -> tuple[dict, float, str]:
    """pytest in the copy: ({node id: "passed" | "failed" | "skipped"}, seconds, its tail)."""
    report = copy / "mutant-report.xml"
    env = dict(
        os.environ,
        PYTHONPATH=str(copy),
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        OMPI_MCA_btl_tcp_if_include="lo",
    )
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={report}", *tests]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
        tail = (p.stdout + p.stderr)[-1500:]
    except subprocess.TimeoutExpired:
        return {"(timeout)": "failed"}, time.perf_counter() - t0, f"timed out after {timeout:.0f} s"
    results = {}
    if report.exists():
        for case in ET.parse(report).getroot().iter("testcase"):
            path = case.get("file") or case.get("classname", "").replace(".", "/") + ".py"
            node = f"{path}::{case.get('name')}"
            kinds = {child.tag for child in case}
            results[node] = (
                "failed" if kinds & {"failure", "error"} else "skipped" if "skipped" in kinds else "passed"
            )
    if not results:  # a collection error: the mutant broke the import
        results["(collection)"] = "failed"
    return results, time.perf_counter() - t0, tail


def matches(node: str, selector: str) -> bool:
    """A node id of the report against a listed test (a file, a test, a parametrised test)."""
    file, _, name = selector.partition("::")
    node_file, _, node_name = node.partition("::")
    if not node_file.endswith(file.removeprefix("tests/")):
        return False
    return not name or node_name == name or node_name.startswith(name + "[")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="these mutants only")
    ap.add_argument("--tests", nargs="+", help="run these tests against every mutant instead of its own")
    ap.add_argument("--list", action="store_true", help="list the mutants and stop")
    ap.add_argument("--clean", action="store_true", help="first run the tests on the unmutated copy")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per mutant (3600)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copies (their paths are printed)")
    args = ap.parse_args(argv)
    mutants = load()
    if args.only:
        unknown = set(args.only) - {m["name"] for m in mutants}
        if unknown:
            raise SystemExit(f"--only: unknown mutants {sorted(unknown)}")
        mutants = [m for m in mutants if m["name"] in args.only]
    if args.list:
        for m in mutants:
            print(f"{m['name']:32s} {m['file']}: {m['what']}")
        return 0
    rows, bad = [], False
    with tempfile.TemporaryDirectory(prefix="gelfem-mutants-") as tmp:
        if args.clean:
            tests = args.tests or sorted({t for m in mutants for t in m["tests"]})
            clean = Path(tmp) / "clean"
            copy_checkout(clean)
            res, sec, tail = run_tests(clean, tests, args.timeout)
            failed = [n for n, r in res.items() if r == "failed"]
            print(f"unmutated: {len(res)} tests in {sec:.0f} s, {len(failed)} failed", flush=True)
            if failed:
                print("\n".join(failed) + "\n" + tail)
                return 1
        for m in mutants:
            tests = args.tests or m["tests"]
            if not tests:
                print(f"{m['name']}: no tests listed (give --tests)", flush=True)
                rows.append((m, [], [], 0.0))
                bad = True
                continue
            copy = Path(tmp) / m["name"].replace("/", "_")
            copy_checkout(copy)
            apply(copy, m)
            res, sec, tail = run_tests(copy, tests, args.timeout)
            caught = sorted(n for n, r in res.items() if r == "failed")
            missing = (
                [t for t in m["tests"] if not any(matches(n, t) for n in caught)] if not args.tests else []
            )
            rows.append((m, caught, missing, sec))
            bad |= not caught or bool(missing)
            state = f"caught by {len(caught)} of {len(res)}" if caught else f"SURVIVED {len(res)} tests"
            print(f"{m['name']}: {state} in {sec:.0f} s", flush=True)
            for n in caught:
                print(f"    {n}")
            for t in missing:
                print(f"    listed but not catching it: {t}")
            if not caught:
                print(tail)
            if args.keep:
                kept = Path(tempfile.mkdtemp(prefix=f"gelfem-mutant-{m['name'].replace('/', '_')}-"))
                shutil.copytree(copy, kept, dirs_exist_ok=True)
                print(f"    kept in {kept}")
            shutil.rmtree(copy, ignore_errors=True)
    print("\n| mutant | file | caught by |\n|---|---|---|")
    for m, caught, missing, _ in rows:
        names = ", ".join(n.removeprefix("tests/") for n in caught) or "**survived**"
        print(f"| {m['name']} | {m['file']} | {names} |")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
