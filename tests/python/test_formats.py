"""Output formats read by meshio and Gmsh, `dcmesh check` against TetGen and numpy, and the
SVG pictures. Run by .ci/run as `python3 -m pytest -q tests/python`; the binary is
$DCMESH_BIN or target/release/dcmesh (built by `cargo test --release`)."""

import json
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("DCMESH_BIN", ROOT / "target" / "release" / "dcmesh"))
FLOWER = ROOT / "examples" / "data" / "flower.svg"


def run(*args):
    done = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done


def icosphere(path, subdivisions=2):
    """A unit icosphere as OBJ."""
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    v = [np.array(p, float) / np.linalg.norm(p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        cache, nf = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                cache[key] = len(v) - 1
            return cache[key]

        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    with open(path, "w") as out:
        for p in v:
            out.write("v %.17g %.17g %.17g\n" % tuple(p))
        for a, b, c in f:
            out.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
    return path


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    return icosphere(tmp_path_factory.mktemp("sphere") / "sphere.obj")


def mesh_to(tmp, source, ext, *extra, kind="tet"):
    out = tmp / f"out{len(list(tmp.iterdir()))}.{ext}"
    report = tmp / f"{out.name}.json"
    run(kind, source, "-o", out, "--region", "both", "--max-level", "4", "--report", report,
        "--quiet", *extra)
    return out, json.loads(report.read_text())


def tag_counts(mesh, cell_type, key):
    counts = {}
    for block, data in zip(mesh.cells, mesh.cell_data[key]):
        if block.type == cell_type:
            for tag, n in zip(*np.unique(data, return_counts=True)):
                counts[int(tag)] = counts.get(int(tag), 0) + int(n)
    return counts


def expected(report):
    cells = {t: n for t, n in ((1, report["interior_elements"]), (2, report["exterior_elements"]))
             if n}
    facets = {g["tag"]: g["count"] for g in report["boundary_facets"]}
    return cells, facets


@pytest.mark.parametrize("ext,extra", [("vtu", ()), ("vtk", ()), ("vtk", ("--binary",)),
                                       ("msh", ()), ("msh", ("--binary",)), ("mesh", ()),
                                       ("inp", ())])
@pytest.mark.parametrize("dim", [2, 3])
def test_meshio_reads_counts_of_the_report(tmp_path, sphere, ext, extra, dim):
    source, kind = (sphere, "tet") if dim == 3 else (FLOWER, "tri")
    path, report = mesh_to(tmp_path, source, ext, *extra, kind=kind)
    mesh = meshio.read(path)
    cell, facet = ("tetra", "triangle") if dim == 3 else ("triangle", "line")
    assert len(mesh.points) == report["vertices"]
    assert sum(len(b.data) for b in mesh.cells if b.type == cell) == report["elements"]
    cells, facets = expected(report)
    names = [g["name"] for g in report["boundary_facets"]]
    assert names[-1] == "box" and all(n.startswith("interface") for n in names[:-1]), names
    assert len(names) == (2 if dim == 3 else 3), "the flower has two outlines, a sphere one"
    if ext in ("vtu", "vtk"):
        assert tag_counts(mesh, cell, "region") == cells
        assert tag_counts(mesh, facet, "boundary") == facets
    elif ext == "msh":
        assert tag_counts(mesh, cell, "gmsh:physical") == cells
        assert tag_counts(mesh, facet, "gmsh:physical") == facets
        groups = {name: tuple(v) for name, v in mesh.field_data.items()}
        assert groups["interior"] == (1, dim) and groups["exterior"] == (2, dim)
        for g in report["boundary_facets"]:
            assert groups[g["name"]] == (g["tag"], dim - 1)
    elif ext == "mesh":
        assert tag_counts(mesh, cell, "medit:ref") == cells
        assert tag_counts(mesh, facet, "medit:ref") == facets
    elif ext == "inp":
        sizes = {name: sum(len(s) for s in sets) for name, sets in mesh.cell_sets.items()}
        assert sizes["interior"] == report["interior_elements"]
        assert sizes["exterior"] == report["exterior_elements"]
        text = path.read_text().split("*SURFACE, TYPE=ELEMENT, NAME=")[1:]
        surfaces = {block.split("\n")[0]: len(block.strip().split("\n")) - 1 for block in text}
        by_name = {g["name"]: g["count"] for g in report["boundary_facets"]}
        assert surfaces == by_name


@pytest.mark.parametrize("ext", ["obj", "ply"])
def test_boundary_surface_outputs(tmp_path, sphere, ext):
    path, report = mesh_to(tmp_path, sphere, ext)
    mesh = meshio.read(path)
    triangles = sum(len(b.data) for b in mesh.cells if b.type == "triangle")
    facets = {g["name"]: g["count"] for g in report["boundary_facets"]}
    # Each region's boundary: the interface once per side, and the box.
    assert triangles == 2 * facets["interface"] + facets["box"]


def physical_groups(gmsh):
    """The open model's physical groups, name -> (dimension, tag), and their element counts."""
    groups = {gmsh.model.getPhysicalName(d, t): (d, t) for d, t in gmsh.model.getPhysicalGroups()}
    counts = {}
    for name, (d, t) in groups.items():
        n = 0
        for entity in gmsh.model.getEntitiesForPhysicalGroup(d, t):
            _, tags, _ = gmsh.model.mesh.getElements(d, entity)
            n += sum(len(x) for x in tags)
        counts[name] = n
    return groups, counts


@pytest.mark.parametrize("binary", [False, True])
def test_gmsh_opens_msh(tmp_path, sphere, binary):
    gmsh = pytest.importorskip("gmsh")
    extra = ("--binary",) if binary else ()
    path, report = mesh_to(tmp_path, sphere, "msh", *extra)
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        groups, counts = physical_groups(gmsh)
        assert groups == {"interior": (3, 1), "exterior": (3, 2), "interface": (2, 1),
                          "box": (2, 2)}
        cells, facets = expected(report)
        assert counts["interior"] == cells[1] and counts["exterior"] == cells[2]
        assert counts["interface"] == facets[1] and counts["box"] == facets[2]
        nodes, _, _ = gmsh.model.mesh.getNodes()
        assert len(nodes) == report["vertices"]
    finally:
        gmsh.finalize()


def dihedrals(points, tets):
    """Every dihedral angle of every tetrahedron, in degrees (numpy, from face normals)."""
    p = points[tets]
    out = []
    for i, j in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]:
        k, l = [m for m in range(4) if m not in (i, j)]
        edge = p[:, j] - p[:, i]
        edge /= np.linalg.norm(edge, axis=1)[:, None]
        # Components of the two other vertices orthogonal to the edge.
        u = p[:, k] - p[:, i]
        w = p[:, l] - p[:, i]
        u -= (u * edge).sum(1)[:, None] * edge
        w -= (w * edge).sum(1)[:, None] * edge
        cos = (u * w).sum(1) / np.linalg.norm(u, axis=1) / np.linalg.norm(w, axis=1)
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.concatenate(out)


def test_check_agrees_with_numpy_on_a_tetgen_sphere(tmp_path, sphere):
    tetgen = shutil.which("tetgen")
    if tetgen is None:
        pytest.skip("tetgen is not installed")
    obj = meshio.read(sphere)
    stl = tmp_path / "sphere.stl"
    meshio.write(stl, obj, binary=False)
    subprocess.run([tetgen, "-pq1.4Q", str(stl)], check=True, cwd=tmp_path,
                   capture_output=True)
    tets = meshio.read(tmp_path / "sphere.1.ele", file_format="tetgen")
    msh = tmp_path / "tetgen.msh"
    meshio.write(msh, tets, file_format="gmsh22", binary=False)
    report_path = tmp_path / "check.json"
    done = subprocess.run([str(BIN), "check", str(msh), "--report", str(report_path)],
                          capture_output=True, text=True)
    assert done.returncode in (0, 2), done.stderr
    report = json.loads(report_path.read_text())
    angles = dihedrals(tets.points, tets.cells_dict["tetra"])
    assert report["elements"] == len(tets.cells_dict["tetra"])
    assert report["vertices"] == len(tets.points)
    assert abs(report["dihedral_min_deg"] - angles.min()) < 0.01
    assert abs(report["dihedral_max_deg"] - angles.max()) < 0.01
    assert sum(report["dihedral_histogram"]) == len(angles)
    # The same mesh straight from TetGen's own files.
    direct = tmp_path / "direct.json"
    subprocess.run([str(BIN), "check", str(tmp_path / "sphere.1.node"), "--report",
                    str(direct), "--quiet"], capture_output=True)
    again = json.loads(direct.read_text())
    assert again["dihedral_min_deg"] == report["dihedral_min_deg"]
    assert again["elements"] == report["elements"]


def bars(svg):
    root = ET.parse(svg).getroot()
    return root, [e for e in root.iter("{http://www.w3.org/2000/svg}rect")
                  if e.get("class") == "bar"]


def test_pictures(tmp_path):
    hist, picture = tmp_path / "h.svg", tmp_path / "p.svg"
    path, report = mesh_to(tmp_path, FLOWER, "msh", "--histogram", str(hist), "--picture",
                           str(picture), kind="tri")
    _, found = bars(hist)
    assert len(found) == sum(1 for c in report["histogram"] if c > 0)
    root = ET.parse(picture).getroot()
    polygons = [e for e in root.iter("{http://www.w3.org/2000/svg}polygon")
                if e.get("class") == "tri"]
    assert len(polygons) == report["elements"]
    paths = [e for e in root.iter("{http://www.w3.org/2000/svg}path")
             if e.get("class") == "boundary"]
    assert len(paths) == len(report["boundary_facets"])
    # `check` draws the same histogram from the written mesh.
    again = tmp_path / "again.svg"
    run("check", path, "--histogram", again, "--quiet")
    _, found_again = bars(again)
    assert len(found_again) == len(found)
