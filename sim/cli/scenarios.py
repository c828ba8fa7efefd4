"""`skyscout scenarios`: the shipped scenarios and campaigns, each with its description.

A shipped one can be named without a path (`skyscout fly map1-heading0`,
`skyscout campaign map1-wind`); the list says where the files are, to copy and edit.
"""

from __future__ import annotations

import textwrap

import yaml

from skyscout.sim.core.resources import campaign_dir, scenario_dir, shipped_campaigns, shipped_scenarios


def _description(path) -> str:
    """The file's `description` (its first sentence-sized line), or '' when it has none."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return "(unreadable)"
    text = data.get("description", "") if isinstance(data, dict) else ""
    return " ".join(str(text).split())


def listing(width: int = 100) -> str:
    """The two tables as text: name, then the description wrapped under it."""
    lines = []
    for title, folder, paths in (("scenarios", scenario_dir(), shipped_scenarios()),
                                 ("campaigns", campaign_dir(), shipped_campaigns())):
        lines.append(f"{title} ({folder}):")
        names = [p.stem for p in paths]
        pad = max(map(len, names), default=0) + 2
        for name, path in zip(names, paths):
            text = textwrap.wrap(_description(path), width=max(width - pad - 2, 30)) or [""]
            lines.append(f"  {name:<{pad}}{text[0]}")
            lines.extend(f"  {'':<{pad}}{t}" for t in text[1:])
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def run(args) -> int:
    print(listing(), end="")
    return 0
