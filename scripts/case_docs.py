#!/usr/bin/env python3
"""Write docs/case-files.md from the case schema's doc comments (src/case.rs, and the named
choices' enums wherever they live). Every field's doc line gives its unit and default; this
script only gathers them. tests/docs.rs fails when a field is missing from the page.

    python3 scripts/case_docs.py            # rewrite docs/case-files.md
    python3 scripts/case_docs.py --check    # exit 1 if the page is not up to date
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
TABLES = [  # struct, TOML path, heading text
    ("Case", "", "top level"),
    ("DomainCfg", "domain", None),
    ("FluidCfg", "fluid", None),
    ("Discretisation", "discretisation", None),
    ("SchemeCfg", "scheme", None),
    ("TimeCfg", "time", None),
    ("InitialCfg", "initial", None),
    ("OutputCfg", "output", None),
    ("WallCfg", "walls[]", None),
    ("DiagnosticsCfg", "diagnostics", None),
    ("ProbeCfg", "diagnostics.probes[]", None),
    ("BodyCfg", "bodies[]", None),
    ("UndulationCfg", "bodies[].undulation", None),
    ("CheckCfg", "check[]", None),
    ("RefinementCfg", "refinement", None),
    ("BoxCfg", "refinement.boxes[]", None),
]
TOP_TABLES = {"domain", "fluid", "discretisation", "scheme", "time", "initial", "output",
              "walls", "diagnostics", "check", "bodies", "refinement"}


def snake(name):
    return re.sub(r"(?<=[a-z0-9])([A-Z])", r"_\1", name).lower()


def parse_items(text):
    """(kind, name, doc, body lines) for every pub struct and pub enum."""
    items, doc, lines = [], [], text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        m = re.match(r"pub (struct|enum) (\w+)", line)
        if line.startswith("///"):
            doc.append(line[3:].strip())
        elif m and line.rstrip().endswith("{"):
            body = []
            i += 1
            while not lines[i].startswith("}"):
                body.append(lines[i])
                i += 1
            items.append((m.group(1), m.group(2), " ".join(doc), body))
            doc = []
        elif not line.startswith("#["):
            doc = []
        i += 1
    return items


def members(body, enum):
    """(name, type or None, doc, serde attributes) of the fields or variants of a body."""
    out, doc, attrs = [], [], []
    for line in body:
        s = line.strip()
        if s.startswith("///"):
            doc.append(s[3:].strip())
        elif s.startswith("#["):
            attrs.append(s)
        elif enum and re.match(r"^[A-Z]\w*,?$", s):
            out.append((s.rstrip(","), None, " ".join(doc), attrs))
            doc, attrs = [], []
        elif not enum and s.startswith("pub "):
            name, ty = s[4:].split(":", 1)
            out.append((name.strip(), ty.strip().rstrip(","), " ".join(doc), attrs))
            doc, attrs = [], []
    return out


def main():
    sources = [ROOT / "src/case.rs"] + sorted((ROOT / "src").glob("*/*.rs"))
    items = {}
    for path in sources:
        for kind, name, doc, body in parse_items(path.read_text()):
            items.setdefault(name, (kind, doc, body))

    def choices(ty):
        base = re.sub(r"^(Option|Vec)<(.*)>$", r"\2", ty)
        item = items.get(base)
        if not item or item[0] != "enum":
            return None
        body = item[2]
        rename = any("rename_all = \"snake_case\"" in l for l in body) or True
        vs = members(body, enum=True)
        return [(snake(v) if rename else v, d) for v, _, d, _ in vs]

    out = ["# Case files", "",
           "A case is a TOML file (`cases/*.toml`). Every field below has its unit and its default in",
           "its line; a field left out takes the default, an unknown field or name is an error naming",
           "the field and what is allowed. `--set KEY=VALUE` changes any field from the command line",
           "by its dotted path (`--set discretisation.dx=0.0074`, `--set 'bodies[0].free=[\"x\"]'`).",
           "", "This page is generated from the schema's doc comments (`src/case.rs`) by",
           "`python3 scripts/case_docs.py`; `tests/docs.rs` checks that it names every field.", ""]
    for struct, path, heading in TABLES:
        kind, doc, body = items[struct]
        title = f"## `[{path}]`" if path and not path.endswith("[]") else (
            f"## `[[{path[:-2]}]]`" if path else "## The top level")
        if path.endswith("[]") and "." in path:
            title = f"## `{path}`"
        out += [title, "", doc, "", "| field | meaning |", "| --- | --- |"]
        for name, ty, fdoc, attrs in members(body, enum=False):
            if not path and name in TOP_TABLES:
                continue
            key = f"{path}.{name}" if path else name
            text = fdoc or "(no doc line)"
            ch = choices(ty)
            if ch:
                text += " One of: " + "; ".join(f"`{v}`: {d.rstrip('.')}" for v, d in ch) + "."
            text = text.replace("|", "\\|")
            out.append(f"| `{key}` | {text} |")
        out.append("")
    page = "\n".join(out).rstrip() + "\n"
    dest = ROOT / "docs/case-files.md"
    if "--check" in sys.argv:
        if dest.read_text() != page:
            print("docs/case-files.md is out of date: python3 scripts/case_docs.py", file=sys.stderr)
            sys.exit(1)
        return
    dest.write_text(page)


if __name__ == "__main__":
    main()
