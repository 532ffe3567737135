"""docs/methods/<method>.md, one page per method, generated from what defines it: its module's docstring (its
paper and equation), its Method entry (base, what it loads, α, options with their schema), the shipped configs
that run it, and the bullets of docs/methods.md that name it (its deviations and measured results).

    python tools/method_pages.py           # write the pages
    python tools/method_pages.py --check   # exit 1 when a page is not what the sources give (tests/test_methods.py)
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
PAGES = REPO / "docs" / "methods"
CONFIGS = ("config.yaml", "paper.yaml", "envs.yaml", "smoke.yaml")


def method_modules() -> dict[str, object]:
    """method name -> the module of wsrl.methods that defines it (its METHOD)."""
    import wsrl.methods

    found = {}
    for info in pkgutil.iter_modules(wsrl.methods.__path__):
        module = importlib.import_module(f"wsrl.methods.{info.name}")
        if hasattr(module, "METHOD"):
            found[module.METHOD.name] = module
    return dict(sorted(found.items()))


def bullets_naming(name: str, methods_page: str) -> list[str]:
    """The top-level bullets of docs/methods.md whose opening names `name` in backticks."""
    blocks, current = [], None
    for line in methods_page.splitlines():
        if line.startswith("* "):
            current = [line]
            blocks.append(current)
        elif current is not None and (line.startswith("  ") or line == ""):
            current.append(line)
        else:
            current = None
    return ["\n".join(block).rstrip() for block in blocks if f"`{name}`" in block[0][:400]]


def configured(name: str) -> list[str]:
    rows = []
    for file in CONFIGS:
        config = yaml.safe_load((REPO / "config" / file).read_text())
        entry = config.get("methods", {}).get(name)
        if entry is None:
            continue
        grid = ", ".join(f"{key} {value}" for key, value in entry.items() if key in ("alphas", "seeds"))
        rows.append(f"| `config/{file}` | {grid or 'the study seeds'} |")
    return rows


def page(name: str, module) -> str:
    method = module.METHOD
    doc = (module.__doc__ or "").strip()
    lines = [f"# {name}", "", method.summary + ".", "",
             "| base | starts from | α means | α domain | own pretraining | published after the paper | module |",
             "|---|---|---|---|---|---|---|",
             f"| {method.base} | {', '.join(method.loads) or 'nothing (from scratch)'} | {method.alpha or '–'} | "
             f"{method.alpha_domain or '–'} | {'yes' if method.changes_pretraining else 'no'} | "
             f"{'yes' if method.since_paper else 'no'} | `wsrl/methods/{module.__name__.rsplit('.', 1)[1]}.py` |",
             "", "## What it changes, and its equation", "", "From its module's docstring:", "", "```text", doc,
             "```", ""]
    if method.options:
        lines += ["## Options", "", f"Under `config.methods.{name}` (every one required; checked before any job "
                  "starts):", "", "| option | schema |", "|---|---|"]
        for option, schema in method.options.items():
            text = ", ".join(f"{k}: {v}" for k, v in schema.items()).replace("|", "\\|")
            lines.append(f"| `{option}` | {text} |")
        lines.append("")
    rows = configured(name)
    lines += ["## In the shipped configs", ""]
    lines += (["| config | grid |", "|---|---|", *rows] if rows else ["None of the shipped configs runs it."]) + [""]
    notes = bullets_naming(name, (REPO / "docs" / "methods.md").read_text())
    if notes:
        lines += ["## Deviations and measurements", "", "From the [Methods](../methods.md) page:", "", *notes, ""]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    wanted = {PAGES / f"{name}.md": page(name, module) for name, module in method_modules().items()}
    stale = [path for path, text in wanted.items() if not path.is_file() or path.read_text() != text]
    extra = sorted(set(PAGES.glob("*.md")) - set(wanted)) if PAGES.is_dir() else []
    nav = (REPO / "mkdocs.yml").read_text()
    unlisted = [path for path in wanted if f"methods/{path.name}" not in nav]
    if args.check:
        for path in [*stale, *extra]:
            print(f"{path.relative_to(REPO)} is not what tools/method_pages.py writes: run it", file=sys.stderr)
        for path in unlisted:
            print(f"mkdocs.yml's nav does not list methods/{path.name}", file=sys.stderr)
        return 1 if stale or extra or unlisted else 0
    PAGES.mkdir(parents=True, exist_ok=True)
    for path, text in wanted.items():
        path.write_text(text)
    for path in extra:
        path.unlink()
    print(f"wrote {len(wanted)} method pages under {PAGES.relative_to(REPO)}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
