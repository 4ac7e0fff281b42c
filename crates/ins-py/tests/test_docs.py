"""Every ```sh, ```console and ```python block of README.md and docs/*.md runs
as written, in order, from a fresh clone.

Each page's blocks run one after the other in one scratch folder that looks
like the repository root (its top-level entries linked in, ``../shared`` beside
it), so a block may use what an earlier block of the same page wrote. Shell
blocks run under ``bash -e`` with the ``ins-cli`` binary of the build
(``$INS_CLI``, CI's debug build) first on PATH; ``console`` blocks run their
``$ `` lines; python blocks run in this interpreter (the venv with the ins_py
wheel CI just built).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from conftest import IN_CI, REPO

PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]

# A block is skipped when it holds one of these, and only then. Each is a block
# that cannot run in CI; keep such blocks small and apart from runnable ones.
SKIP = {
    # a real device on a serial port (or a Bluetooth one) is not there
    "/dev/tty": "needs a serial device",
    "/dev/rfcomm": "needs a serial device",
    # a live viewer window: `--rerun` spawns the rerun viewer
    "--rerun": "opens a viewer window",
    # serves the simulated device on a pty until stopped: for another program
    "--pty": "serves a pty until stopped",
    # builds and installs of what CI builds itself already (minutes each in
    # release); CI runs the debug ins-cli and the wheel it built instead
    "cargo install": "CI puts its own build on PATH",
    "cargo run --release": "a release build: CI runs its debug build instead",
    "cargo build --release": "a release build: CI runs its debug build instead",
    "cargo test": "what .ci/run runs",
    "bash .ci/run": "this test is part of it",
    "pip install": "CI installs the wheel it built",
}


@dataclass
class Block:
    page: Path
    line: int
    lang: str
    code: str

    def skip_reason(self) -> str | None:
        for pattern, why in SKIP.items():
            if pattern in self.code:
                return f"{pattern!r}: {why}"
        return None


FENCE = re.compile(r"^```(\w*)\s*$")


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of a page in order (every language; filtered by the caller)."""
    out: list[Block] = []
    lang: str | None = None
    start = 0
    body: list[str] = []
    for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), start=1):
        m = FENCE.match(line)
        if lang is None and m:
            lang, start, body = m.group(1), n, []
        elif lang is not None and line.startswith("```"):
            out.append(Block(page, start, lang, "\n".join(body) + "\n"))
            lang = None
        elif lang is not None:
            body.append(line)
    assert lang is None, f"{page}: block opened at line {start} is not closed"
    return out


def console_commands(code: str) -> str:
    """The ``$ `` lines of a console block (the rest is output)."""
    return "\n".join(line[2:] for line in code.splitlines() if line.startswith("$ ")) + "\n"


def scratch_root(tmp: Path, shared: Path) -> Path:
    """A folder that reads like the repository root, ``../shared`` beside it."""
    root = tmp / "repo"
    root.mkdir()
    for entry in REPO.iterdir():
        if entry.name in {".git", "target", "out"} or entry.name.startswith(".venv"):
            continue
        (root / entry.name).symlink_to(entry)
    (tmp / "shared").symlink_to(shared)
    return root


def ins_cli_dir() -> Path:
    exe = os.environ.get("INS_CLI")
    if exe:
        return Path(exe).parent
    for profile in ("debug", "release"):
        d = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / profile
        if (d / "ins-cli").is_file():
            return d
    if IN_CI:
        pytest.fail("the ins-cli binary is missing, and CI=true requires it")
    pytest.skip("the ins-cli binary is not built (cargo build -p ins-cli or set INS_CLI)")


def test_the_pages_have_runnable_blocks() -> None:
    runnable = [b for p in PAGES for b in blocks(p) if b.lang in {"sh", "console", "python"}]
    assert len(runnable) >= 8, runnable
    assert any(b.page.name == "README.md" and b.lang == "python" for b in runnable)


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(REPO).as_posix() for p in PAGES])
def test_every_block_runs(page: Path, tmp_path: Path, shared_data: Path) -> None:
    todo = [b for b in blocks(page) if b.lang in {"sh", "console", "python"}]
    if not todo:
        pytest.skip("no sh/console/python block")
    root = scratch_root(tmp_path, shared_data.parent)
    env = dict(os.environ)
    env["PATH"] = f"{ins_cli_dir()}{os.pathsep}{env['PATH']}"
    env.pop("INS_CLI", None)
    skipped = []
    for b in todo:
        where = f"{b.page.relative_to(REPO)}:{b.line}"
        reason = b.skip_reason()
        if reason:
            skipped.append(f"{where} ({reason})")
            continue
        if b.lang == "python":
            cmd = [sys.executable, "-c", b.code]
        else:
            code = console_commands(b.code) if b.lang == "console" else b.code
            cmd = ["bash", "-e", "-o", "pipefail", "-c", code]
        r = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, (
            f"{where}: the {b.lang} block exited with {r.returncode}\n--- block\n{b.code}"
            f"--- stdout (tail)\n{r.stdout[-3000:]}\n--- stderr (tail)\n{r.stderr[-3000:]}"
        )
    if skipped:
        print("skipped blocks:", *skipped, sep="\n  ")
