"""The Slurm executor: DIR/sweep.sbatch, a job array whose task i runs point i.

The task body is ``lsmshock sweep-point DIR --index $SLURM_ARRAY_TASK_ID --threads
$SLURM_CPUS_PER_TASK`` (through the Python that wrote the script, or $LSMSHOCK_PYTHON),
so a task skips, resumes or retries its point exactly as the local executor would, and
writes its own manifest row. The array lists only the points that need running
(``--array=0-11%4``, ``--array=2,5-7``), ``%K`` with ``--max-running``. Slurm's SIGTERM at
the time limit reaches the run, which checkpoints: submitting the same sweep again
resumes it. With ``analyze`` a second script, DIR/sweep-analyze.sbatch, builds the
comparison once the array has ended (``--dependency=afterany``).
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
from pathlib import Path


def array_spec(indices: list[int], max_running: int | None) -> str:
    """``0-3,7,9-10`` (+ ``%K``) of sorted indices."""
    parts, run = [], []
    for i in sorted(indices):
        if run and i == run[-1] + 1:
            run.append(i)
            continue
        if run:
            parts.append(_span(run))
        run = [i]
    if run:
        parts.append(_span(run))
    return ",".join(parts) + (f"%{max_running}" if max_running else "")


def _span(run: list[int]) -> str:
    return str(run[0]) if len(run) == 1 else f"{run[0]}-{run[-1]}"


def _header(name: str, log: str, threads: int, options: dict, extra: list[str]) -> list[str]:
    lines = ["#!/bin/bash", f"#SBATCH --job-name={name}", f"#SBATCH --output={log}"]
    lines.append(f"#SBATCH --cpus-per-task={threads}")
    for opt in ("partition", "time", "mem", "account"):
        if options.get(opt):
            lines.append(f"#SBATCH --{opt}={options[opt]}")
    return lines + [f"#SBATCH {a}" for a in extra]


def write_scripts(
    sweep_dir: Path,
    indices: list[int],
    threads: int,
    flags: list[str],
    options: dict,
    extra: list[str],
    analyze: bool,
) -> list[Path]:
    """DIR/sweep.sbatch (and DIR/sweep-analyze.sbatch with ``analyze``); their paths."""
    d = sweep_dir.resolve()
    (d / "logs").mkdir(exist_ok=True)
    py = f'"${{LSMSHOCK_PYTHON:-{sys.executable}}}"'
    head = _header(
        f"lsmshock-{d.name}", str(d / "logs" / "slurm-%A_%a.out"), threads, options, extra
    )
    body = [
        *head[:2],
        f"#SBATCH --array={array_spec(indices, options.get('max_running'))}",
        *head[2:],
        "# Made by `lsmshock sweep --executor slurm`: task i runs point i of the sweep in",
        f"# {d} (manifest.csv there). Submit with sbatch; resubmitting resumes.",
        "set -uo pipefail",
        'export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"',
        ': "${SLURM_ARRAY_TASK_ID:?a Slurm job array task: submit this script with sbatch}"',
        f"exec {py} -m lsmshock.cli sweep-point {shlex.quote(str(d))} "
        f'--index "$SLURM_ARRAY_TASK_ID" --threads "${{SLURM_CPUS_PER_TASK:-{threads}}}"'
        + "".join(f" {shlex.quote(f)}" for f in flags),
        "",
    ]
    script = d / "sweep.sbatch"
    script.write_text("\n".join(body), encoding="utf-8")
    out = [script]
    if analyze:
        log = str(d / "logs" / "slurm-analyze-%j.out")
        head = _header(f"lsmshock-{d.name}-analyze", log, 1, options, extra)
        figs = " --no-figures" if "--no-figures" in flags else ""
        run = f"exec {py} -m lsmshock.cli sweep-analyze {shlex.quote(str(d))}{figs}"
        lines = [*head, "set -uo pipefail", run, ""]
        (d / "sweep-analyze.sbatch").write_text("\n".join(lines), encoding="utf-8")
        out.append(d / "sweep-analyze.sbatch")
    return out


def submit(scripts: list[Path]) -> list[str] | None:
    """Submit the array (and the analysis after it) with sbatch; the job ids, or None
    when sbatch is not on PATH. CalledProcessError when sbatch refuses."""
    sbatch = shutil.which("sbatch")
    if sbatch is None:
        return None
    ids = []
    for script in scripts:
        cmd = [sbatch, "--parsable"]
        if ids:
            cmd.append(f"--dependency=afterany:{ids[0]}")
        res = subprocess.run([*cmd, str(script)], capture_output=True, text=True, check=True)
        ids.append(res.stdout.strip().split(";")[0])
    return ids
