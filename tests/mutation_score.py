"""The mutation score of `make mutation`, per module, from mutmut's results.

A mutant counts as killed when a test failed or timed out on it. Every mutant that is not killed must be
listed in ``tests/equivalent_mutants.toml`` with why it behaves as the original (an equivalent mutant);
the run fails on any other survivor, and on a module below the target share of killed mutants.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from collections import Counter, defaultdict
from pathlib import Path

TARGET = 0.90
KILLED = {"killed", "timeout"}
EQUIVALENTS = Path(__file__).with_name("equivalent_mutants.toml")
MUTANT_LINE = re.compile(r"^\s*(?P<name>\S+): (?P<status>.+?)\s*$")
MODULE = re.compile(r"^(?P<module>.+?)\.x[_ǁ]")


def statuses(mutmut: str) -> dict[str, str]:
    """Each mutant's status as `mutmut results --all true` prints it."""
    output = subprocess.run([mutmut, "results", "--all", "true"], check=True, capture_output=True, text=True).stdout
    found = {}
    for line in output.splitlines():
        match = MUTANT_LINE.match(line)
        if match:
            found[match["name"]] = match["status"]
    return found


def module_of(mutant: str) -> str:
    match = MODULE.match(mutant)
    return match["module"] if match else mutant.rsplit(".", 1)[0]


def report(found: dict[str, str], equivalent: dict[str, str]) -> tuple[list[str], list[str], list[str]]:
    """The score table's lines, the survivors no entry of the equivalents explains, and the modules below
    the target."""
    counts: dict[str, Counter] = defaultdict(Counter)
    unexplained = []
    for mutant, status in sorted(found.items()):
        module = counts[module_of(mutant)]
        module["mutants"] += 1
        if status in KILLED:
            module["killed"] += 1
        elif mutant in equivalent:
            module["equivalent"] += 1
        else:
            module["unexplained"] += 1
            unexplained.append(f"{mutant}: {status}")
    lines = ["| module | mutants | killed | equivalent | unexplained | killed share |", "|---|---|---|---|---|---|"]
    total = sum(counts.values(), Counter())
    for name, module in [*sorted(counts.items()), ("all", total)]:
        share = module["killed"] / module["mutants"] if module["mutants"] else 0.0
        lines.append(f"| {name} | {module['mutants']} | {module['killed']} | {module['equivalent']} "
                     f"| {module['unexplained']} | {share:.1%} |")
    below = [name for name, module in counts.items() if module["killed"] < TARGET * module["mutants"]]
    return lines, unexplained, below


def main() -> int:
    mutmut = str(Path(sys.executable).with_name("mutmut"))
    equivalent = tomllib.loads(EQUIVALENTS.read_text(encoding="utf-8"))["equivalent"]
    found = statuses(mutmut)
    if not found:
        print("no mutmut results: run `mutmut run` first", file=sys.stderr)
        return 2
    stale = sorted(set(equivalent) - set(found))
    lines, unexplained, below = report(found, equivalent)
    print("\n".join(lines))
    for name in stale:
        print(f"listed as equivalent but no longer generated (remove it): {name}")
    for mutant in unexplained:
        print(f"not killed and not listed as equivalent: {mutant}")
    for name in below:
        print(f"{name}: fewer than {TARGET:.0%} of its mutants killed")
    return 1 if unexplained or below else 0


if __name__ == "__main__":
    sys.exit(main())
