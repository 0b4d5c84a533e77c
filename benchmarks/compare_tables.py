"""The ``qpik compare`` tables of the docs: each command below, run from the repository root,
its table written to ``docs/_generated/compare_SCENARIO.md`` (the scenario's description, which
the command prints above the table, left out: the guides tell it).

    python benchmarks/compare_tables.py                                   # every table
    python benchmarks/compare_tables.py --scenario planar_2link_seed --out DIR   # one, elsewhere
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from pathlib import Path

from _common import GENERATED, ROOT, add_out_option, machine

from qpik.experiments.scenario import load_scenario

COMMANDS = (
    "qpik compare tasks/planar_2link_seed.toml",
    "qpik compare tasks/planar_2link_unreachable.toml",
    "qpik compare tasks/panda_joint_limit.toml --plot tasks/panda_joint_limit.png",
    "qpik compare tasks/ur5e_singularity.toml --methods qp,dls,pinv,transpose,qp+adaptive",
    "qpik compare tasks/diffdrive_sideways.toml --methods qp,holonomic,polar,dls",
    "qpik compare tasks/diffdrive_whole_body_reach.toml --methods qp,holonomic,dls",
    "qpik compare tasks/quad_panda_feet_first.toml --methods strict,weighted,nullspace,dls",
    "qpik compare tasks/humanoid_feet_first.toml --methods strict,weighted,nullspace,dls",
    "qpik compare tasks/panda_hand_over_elbow.toml --methods strict,weighted,nullspace,dls",
)
"""The commands the guides show, each with its table."""


def scenario_of(command: str) -> Path:
    return Path(shlex.split(command)[2])


def table(command: str) -> str:
    """What ``command`` prints, run from the repository root, less the scenario's description.

    Raises:
        RuntimeError: the command failed on bad input (exit code 2).
    """
    qpik = [sys.executable, "-m", "qpik.experiments.cli", *shlex.split(command)[1:]]
    done = subprocess.run(qpik, cwd=ROOT, capture_output=True, text=True, check=False)
    if done.returncode == 2:
        raise RuntimeError(f"{command}: {done.stderr.strip()}")
    printed = done.stdout
    description = load_scenario(ROOT / scenario_of(command)).description
    if description and printed.startswith(description + "\n"):
        printed = printed[len(description) + 1 :]
    return printed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    names = [scenario_of(command).stem for command in COMMANDS]
    parser.add_argument("--scenario", choices=names, help="only this scenario's table")
    add_out_option(parser)
    args = parser.parse_args()
    folder = args.out if args.out is not None else None if args.scenario else GENERATED
    for name, command in zip(names, COMMANDS, strict=True):
        if args.scenario not in (None, name):
            continue
        text = (
            f"```bash\n{command}\n```\n\nPrinted on {machine()}:\n\n```text\n{table(command)}```\n"
        )
        print(text)
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)
            (folder / f"compare_{name}.md").write_text(text)


if __name__ == "__main__":
    main()
