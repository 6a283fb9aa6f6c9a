#!/usr/bin/env bash
# Build the docs/ site with mkdocs --strict (a broken link or anchor between
# the pages fails the build) and check that every relative link and image in
# README.md points to an existing file (and heading), and that the generated
# blocks of README.md and docs/*.md are well formed. Exits non-zero on any
# problem. mkdocs is installed into .venv when missing (pyproject's [docs]).
# Usage: bash scripts/docs.sh [SITE_DIR]        (default /tmp/skypoint-site)
set -euo pipefail
cd "$(dirname "$0")/.."
SITE="${1:-/tmp/skypoint-site}"

[ -x .venv/bin/python ] || "${PYTHON:-python3}" -m venv .venv
PY=.venv/bin/python
if ! "$PY" -c "import mkdocs" 2>/dev/null; then
  # the version spec has one home: pyproject's optional-dependencies "docs"
  spec=$("$PY" -c "import tomllib; print(*tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['docs'])")
  "$PY" -m pip install -q $spec
fi

# not --quiet: it hides the warnings --strict counts, and the build passes
"$PY" -m mkdocs build --strict --clean -d "$SITE"

"$PY" - <<'PYEOF'
"""README.md's relative links and images, and the generated blocks' markers."""
import re
import sys
from pathlib import Path

ROOT = Path.cwd()
problems = []


def slug(heading: str) -> str:
    # the anchor Python-Markdown's toc extension gives a heading (mkdocs' default)
    text = re.sub(r"[`*_\[\]]|\(.*?\)", "", heading).strip().lower()
    text = re.sub(r"[^\w\s-]", "", text)
    return re.sub(r"[-\s]+", "-", text).strip("-")


def anchors(md: Path) -> set[str]:
    body = re.sub(r"```.*?```", "", md.read_text(encoding="utf-8"), flags=re.S)
    found = set()
    for m in re.finditer(r"^#{1,6}\s+(.*?)\s*#*\s*$", body, re.M):
        explicit = re.search(r"\{#([\w-]+)\}\s*$", m.group(1))      # attr_list's {#id}
        found.add(explicit.group(1) if explicit else slug(m.group(1)))
    return found


readme = ROOT / "README.md"
text = re.sub(r"```.*?```", "", readme.read_text(encoding="utf-8"), flags=re.S)   # code is not links
targets = re.findall(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)", text)
targets += re.findall(r"^\s*\[[^\]]+\]:\s*(\S+)", text, re.M)                     # reference links
targets += re.findall(r"""(?:src|href)\s*=\s*["']([^"']+)["']""", text)            # inline HTML
for target in targets:
    if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):                             # http:, mailto: ...
        continue
    file_part, _, anchor = target.partition("#")
    path = readme if not file_part else (readme.parent / file_part)
    if not path.exists():
        problems.append(f"README.md: link to {target}: no such file")
    elif anchor and path.suffix == ".md" and anchor not in anchors(path):
        problems.append(f"README.md: link to {target}: no heading #{anchor} in {file_part or 'README.md'}")

# the docs pages and anchors that code, shaders, bench and scripts point to ("see docs/lod.md#pooled")
code_refs = 0
for src in sorted(p for d in ("skypoint", "cli", "shaders", "bench", "scripts") for p in (ROOT / d).rglob("*")
                  if p.suffix in (".py", ".glsl", ".sh")):
    for line_no, line in enumerate(src.read_text(encoding="utf-8").splitlines(), start=1):
        for page, anchor in re.findall(r"docs/([\w-]+\.md)(?:#([\w-]+))?", line):
            code_refs += 1
            md = ROOT / "docs" / page
            if not md.exists():
                problems.append(f"{src.relative_to(ROOT)}:{line_no}: docs/{page}: no such page")
            elif anchor and anchor not in anchors(md):
                problems.append(f"{src.relative_to(ROOT)}:{line_no}: docs/{page}#{anchor}: no such heading")

for md in [readme, *sorted((ROOT / "docs").glob("*.md"))]:
    names = []
    for line_no, line in enumerate(md.read_text(encoding="utf-8").splitlines(), start=1):
        m = re.match(r"\s*<!--\s*(BEGIN|END) GENERATED:\s*([\w-]+)\s*-->\s*$", line)
        if m is None:
            if "GENERATED:" in line:
                problems.append(f"{md.relative_to(ROOT)}:{line_no}: malformed generated-block marker")
            continue
        kind, name = m.groups()
        if kind == "BEGIN":
            if names:
                problems.append(f"{md.relative_to(ROOT)}:{line_no}: BEGIN {name} inside block {names[-1]}")
            names.append(name)
        elif not names or names.pop() != name:
            problems.append(f"{md.relative_to(ROOT)}:{line_no}: END {name} without its BEGIN")
    problems += [f"{md.relative_to(ROOT)}: BEGIN {n} without its END" for n in names]

for p in problems:
    print(p, file=sys.stderr)
if problems:
    sys.exit(f"docs check: {len(problems)} problem(s)")
print(f"docs check: README.md links ok ({len(targets)}), code references to docs ok ({code_refs}), "
      "generated blocks ok")
PYEOF
echo "docs site built in $SITE"
