#!/usr/bin/env python3
"""Checks that meshes written by dcmesh load in meshio.

Usage: python3 tests/meshio_check.py FILE...

For each file: reads it with meshio.read, prints the number of points, the number of cells
of each type and the region tags found (cell data 'region' for .vtu, 'gmsh:physical' for
.msh, 'medit:ref' for .mesh, 'region' or 'ply:region' for .ply). Exits with status 1 when a
file cannot be read or has no cells, 2 on bad usage.
"""

import sys


def region_tags(mesh):
    """The sorted set of region tags over all cell blocks, and the cell-data name used."""
    for name in ("region", "gmsh:physical", "medit:ref", "ply:region"):
        blocks = mesh.cell_data.get(name)
        if blocks is not None:
            import numpy

            tags = set()
            for block in blocks:
                tags.update(int(t) for t in numpy.unique(numpy.asarray(block).ravel()))
            return name, sorted(tags)
    return None, []


def check(path):
    """Prints a summary of `path`; returns an error message or None."""
    import meshio

    # .msh is also an ANSYS extension: name the format so that meshio does not try ANSYS
    # first (and print its failure).
    file_format = "gmsh" if path.lower().endswith(".msh") else None
    try:
        mesh = meshio.read(path, file_format=file_format)
    # meshio raises many types, and calls sys.exit when no reader succeeds.
    except SystemExit:
        return f"{path}: meshio cannot read it (see its message above)"
    except Exception as error:
        return f"{path}: meshio cannot read it: {type(error).__name__}: {error}"
    counts = {}
    for block in mesh.cells:
        counts[block.type] = counts.get(block.type, 0) + len(block.data)
    name, tags = region_tags(mesh)
    cells = ", ".join(f"{n} {kind}" for kind, n in counts.items()) or "no cells"
    regions = f"{name} {tags}" if name else "no region tags"
    print(f"{path}: {len(mesh.points)} points; {cells}; {regions}")
    if sum(counts.values()) == 0:
        return f"{path}: no cells"
    return None


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    try:
        import meshio  # noqa: F401
    except ImportError:
        print("meshio is not installed (pip install meshio)", file=sys.stderr)
        return 1
    errors = [e for e in (check(path) for path in argv[1:]) if e]
    for error in errors:
        print(error, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
