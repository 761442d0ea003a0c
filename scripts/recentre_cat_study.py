r"""Write a cat study centred on a spinal parameter file (the next stage of a search).

Each variable of the template study keeps its width and is moved so that its centre is
the file's value, clipped to the parameter's declared range; ``--add KEY=HALF`` adds a
variable of half width ``HALF`` about the file's value, and ``--range KEY=LOW:HIGH`` sets
a variable's range outright (where two parameters' ranges must not overlap). Every other
spinal parameter is fixed at the file's value, and the template's run settings
(``duration=...``, any ``fixed`` entry that is not ``spinal.*``) are kept unless ``--set``
replaces them. The header of the template is not copied: pass the new one with
``--header`` (a text file).

    python scripts/recentre_cat_study.py studies/cat-grounds-cma.toml builtin:cat \
        --add spinal.rhythm.hind_touchdown_rad=0.2 --set duration=10 --out /tmp/next.toml
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tomllib
from pathlib import Path

from locomotor.control.cat_params import GROUPS, load_params, params_to_dict
from locomotor.parameters import bounds_of


def _bounds(group: str, name: str) -> tuple[float | None, float | None]:
    for item in dataclasses.fields(GROUPS[group]):
        if item.name == name:
            bounds = bounds_of(item)
            return (None, None) if bounds is None else (bounds.low, bounds.high)
    raise SystemExit(f"{group}.{name}: not a spinal parameter")


def _variable(key: str, centre: float, half: float) -> tuple[str, float, float]:
    _, group, name = key.split(".")
    low, high = _bounds(group, name)
    a, b = centre - half, centre + half
    if low is not None:
        a = max(a, low)
    if high is not None:
        b = min(b, high)
    return key, a, b


def recentre(template: dict, values: dict, add: dict[str, float], settings: dict[str, str],
             ranges: dict[str, tuple[float, float]] | None = None,
             ) -> tuple[list[str], list[tuple[str, float, float]]]:
    """The new study's fixed entries and variables (key, low, high)."""
    variables = []
    for var in template["variables"]:
        _, group, name = var["key"].split(".")
        half = (var["high"] - var["low"]) / 2
        variables.append(_variable(var["key"], values[group][name], half))
    for key, half in add.items():
        _, group, name = key.split(".")
        variables.append(_variable(key, values[group][name], half))
    ranges = ranges or {}
    variables = [(key, *ranges.get(key, (low, high))) for key, low, high in variables]
    chosen = {key for key, _, _ in variables}
    run = {}
    for entry in template.get("fixed", []):
        key, _, value = entry.partition("=")
        if not key.startswith("spinal."):
            run[key] = value
    run.update(settings)
    fixed = [f"{key}={value}" for key, value in run.items()]
    for group, block in values.items():
        for name, value in block.items():
            key = f"spinal.{group}.{name}"
            if key not in chosen:
                text = str(value).lower() if isinstance(value, bool) else repr(value)
                fixed.append(f"{key}={text}")
    return fixed, variables


def _toml_value(value: object) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    return str(value).lower() if isinstance(value, bool) else str(value)


def main(argv: list[str] | None = None) -> int:
    """Parse the command line, write the study; the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("template", type=Path)
    parser.add_argument("params", help="a parameter file, or builtin:cat")
    parser.add_argument("--add", action="append", default=[], metavar="KEY=HALF")
    parser.add_argument("--range", action="append", default=[], metavar="KEY=LOW:HIGH")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--name", default=None)
    parser.add_argument("--generations", type=int, default=None)
    parser.add_argument("--header", type=Path, default=None)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    template = tomllib.loads(args.template.read_text())
    values = params_to_dict(load_params(args.params))
    add = {}
    for item in args.add:
        key, _, half = item.partition("=")
        add[key] = float(half)
    settings = dict(item.partition("=")[::2] for item in args.set)
    ranges = {}
    for item in args.range:
        key, _, span = item.partition("=")
        low, _, high = span.partition(":")
        ranges[key] = (float(low), float(high))
    fixed, variables = recentre(template, values, add, settings, ranges)
    lines = []
    if args.header is not None:
        lines += [f"# {line}".rstrip() for line in args.header.read_text().splitlines()]
    lines += [f'experiment = "{template["experiment"]}"',
              f'name = "{args.name or template["name"]}"', "", "fixed = ["]
    lines += [f'    "{entry}",' for entry in fixed]
    lines += ["]", f"seed = {template['seed']}",
              f"evaluation_seeds = {template['evaluation_seeds']}", "", "[algorithm]"]
    algorithm = dict(template["algorithm"])
    if args.generations is not None:
        algorithm["generations"] = args.generations
    lines += [f"{key} = {_toml_value(value)}" for key, value in algorithm.items()]
    for key, low, high in variables:
        lines += ["", "[[variables]]", f'key = "{key}"', f"low = {low!r}", f"high = {high!r}"]
    for section in ("objectives", "constraints"):
        for item in template.get(section, []):
            lines += ["", f"[[{section}]]"]
            lines += [f"{key} = {_toml_value(value)}" for key, value in item.items()]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"{args.out}: {len(variables)} variables, {len(fixed)} fixed", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
