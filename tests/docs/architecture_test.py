#!/usr/bin/env python3
"""docs/architecture.md's layer tables against CMake's own view of the library graph.

Usage: architecture_test.py DOCS/architecture.md BUILD/gyrocal_targets.txt

The targets file is written by the top-level CMakeLists.txt at configure time: one line per
gyrocal library, "name|type|LINK_LIBRARIES|INTERFACE_LINK_LIBRARIES". A library's public
links are the INTERFACE_LINK_LIBRARIES entries not wrapped in $<LINK_ONLY:...> (what its
users see); its private links are the rest of LINK_LIBRARIES. Only our own libraries
(gyrocal::x, gyrocal_x) are compared. Every library must have a row in a table whose
header is the layer table's, and each row's "links publicly (ours)" and "links privately
(ours)" cells must name exactly CMake's sets.
"""
import re
import sys

HEADER = ["target", "folder", "links publicly (ours)", "links privately (ours)", "third-party"]


def short(name):
    """gyrocal::x and gyrocal_x -> x (the names the tables use)."""
    name = name.strip().strip("`")
    for prefix in ("gyrocal::", "gyrocal_"):
        if name.startswith(prefix):
            return name[len(prefix):]
    return name


def ours(entry):
    return entry.startswith("gyrocal::") or entry.startswith("gyrocal_")


def read_graph(path):
    graph = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.rstrip("\n")
            if not line:
                continue
            name, _type, links, iface = line.split("|")
            links = [] if not links or links.endswith("-NOTFOUND") else links.split(";")
            iface = [] if not iface or iface.endswith("-NOTFOUND") else iface.split(";")
            public = {short(e) for e in iface if ours(e)}
            private = {short(e) for e in links if ours(e)} - public
            graph[short(name)] = (public, private)
    return graph


def cell_names(cell):
    """'hardware, analysis_base (Earth rate, gravity)' -> {'hardware', 'analysis_base'}."""
    cell = re.sub(r"\([^)]*\)", "", cell)
    names = set()
    for part in cell.split(","):
        part = part.strip().strip("`")
        if part and part not in ("—", "-"):
            names.add(short(part))
    return names


def read_tables(path):
    rows = {}
    with open(path, encoding="utf-8") as f:
        lines = f.read().splitlines()
    i = 0
    while i < len(lines):
        cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
        if cells == HEADER:
            i += 2  # the header and its separator row
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
                target = re.match(r"`([^`]+)`", cells[0])
                if not target:
                    raise SystemExit(f"architecture.md: a row without a `target`: {lines[i]}")
                name = target.group(1)
                if "(executable)" not in cells[0]:
                    if short(name) in rows:
                        raise SystemExit(f"architecture.md: {name} has two rows")
                    rows[short(name)] = (cell_names(cells[2]), cell_names(cells[3]))
                i += 1
        i += 1
    return rows


def main():
    doc, targets = sys.argv[1], sys.argv[2]
    graph = read_graph(targets)
    rows = read_tables(doc)
    errors = []
    for name in sorted(set(graph) - set(rows)):
        errors.append(f"library {name} has no row in docs/architecture.md")
    for name in sorted(set(rows) - set(graph)):
        errors.append(f"docs/architecture.md has a row for {name}, which CMake does not build")
    for name in sorted(set(graph) & set(rows)):
        (cm_pub, cm_priv), (doc_pub, doc_priv) = graph[name], rows[name]
        if cm_pub != doc_pub:
            errors.append(f"{name}: public links are {sorted(cm_pub)} in CMake, "
                          f"{sorted(doc_pub)} in docs/architecture.md")
        if cm_priv != doc_priv:
            errors.append(f"{name}: private links are {sorted(cm_priv)} in CMake, "
                          f"{sorted(doc_priv)} in docs/architecture.md")
    if not graph:
        errors.append(f"{targets} lists no library")
    for e in errors:
        print("FAIL:", e)
    if errors:
        return 1
    print(f"architecture.md matches the {len(graph)} libraries CMake builds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
