"""What a solver sees of dcmesh's output (issue 11): Gmsh finds the physical groups with the
element counts of the report, and scikit-fem (through meshio) finds the `interface` boundary by
name and solves a Poisson problem on the unit ball whose error falls as --max-size halves.

Run by .ci/run after `cargo test --release` built target/release/dcmesh (DCMESH_BIN overrides).
"""

import json

import numpy as np
import pytest

from test_formats import icosphere, run as dcmesh


def write_shell(path, subdivisions):
    """The unit sphere and a sphere of radius 0.5 reversed (normals into the cavity), as OBJ."""
    ball = icosphere(path.with_name("unit.obj"), subdivisions).read_text().splitlines()
    vertices = [line for line in ball if line.startswith("v ")]
    faces = [[int(i) for i in line.split()[1:]] for line in ball if line.startswith("f ")]
    n = len(vertices)
    with open(path, "w") as f:
        f.write("\n".join(vertices) + "\n")
        for line in vertices:
            f.write("v %.17g %.17g %.17g\n" % tuple(0.5 * float(x) for x in line.split()[1:]))
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a, b, c))
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + n, c + n, b + n))
    return path


def facets_once(tets):
    """Faces of the tets (sorted vertex triples) that belong to exactly one of them."""
    faces = np.sort(np.concatenate([tets[:, [1, 2, 3]], tets[:, [0, 2, 3]],
                                    tets[:, [0, 1, 3]], tets[:, [0, 1, 2]]]), axis=1)
    unique, counts = np.unique(faces, axis=0, return_counts=True)
    return {tuple(f) for f in unique[counts == 1]}


def test_gmsh_finds_the_groups_with_the_report_counts(tmp_path):
    gmsh = pytest.importorskip("gmsh")
    ball = icosphere(tmp_path / "ball.obj", 3)
    msh, report_path = tmp_path / "ball.msh", tmp_path / "ball.json"
    dcmesh("tet", ball, "-o", msh, "--region", "both", "--max-level", "4",
           "--report", report_path)
    report = json.loads(report_path.read_text())
    assert report["valid"], report["problems"]

    gmsh.initialize(["", "-v", "0"])
    try:
        gmsh.open(str(msh))
        groups = {}
        for dim, tag in gmsh.model.getPhysicalGroups():
            name = gmsh.model.getPhysicalName(dim, tag)
            elements = []
            for entity in gmsh.model.getEntitiesForPhysicalGroup(dim, tag):
                _, _, nodes = gmsh.model.mesh.getElements(dim, entity)
                elements += [np.asarray(n, dtype=np.int64).reshape(-1, dim + 1) for n in nodes]
            groups[name] = (dim, np.concatenate(elements) if elements else np.zeros((0, dim + 1)))
    finally:
        gmsh.finalize()

    assert {"interior", "exterior", "interface", "box"} <= set(groups), sorted(groups)
    for name, dim in [("interior", 3), ("exterior", 3), ("interface", 2), ("box", 2)]:
        assert groups[name][0] == dim, (name, groups[name][0])
    assert len(groups["interior"][1]) == report["interior_elements"]
    assert len(groups["exterior"][1]) == report["exterior_elements"]
    by_name = {r["name"]: r for r in report["regions"]}
    for name in ["interior", "exterior"]:
        assert len(groups[name][1]) == by_name[name]["elements"]
    facets = {g["name"]: g["count"] for g in report["boundary_facets"]}
    for name in ["interface", "box"]:
        assert len(groups[name][1]) == facets[name], (name, facets)
    # The facets, counted independently from the tets: the interface is the boundary of the
    # interior, the box the boundary of the whole mesh.
    interior, exterior = groups["interior"][1], groups["exterior"][1]
    interface = facets_once(interior)
    box = facets_once(np.concatenate([interior, exterior]))
    assert {tuple(sorted(f)) for f in groups["interface"][1]} == interface
    assert {tuple(sorted(f)) for f in groups["box"][1]} == box


def read_groups(path):
    """{name: (dimension, element count)} of the physical groups of a .msh, read by Gmsh."""
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(["", "-v", "0"])
    try:
        gmsh.open(str(path))
        out = {}
        for dim, tag in gmsh.model.getPhysicalGroups():
            count = 0
            for entity in gmsh.model.getEntitiesForPhysicalGroup(dim, tag):
                _, element_tags, _ = gmsh.model.mesh.getElements(dim, entity)
                count += sum(len(t) for t in element_tags)
            out[gmsh.model.getPhysicalName(dim, tag)] = (dim, count)
        return out
    finally:
        gmsh.finalize()


def test_nested_materials_reach_the_msh(tmp_path):
    """A hollow ball with --regions nested: Gmsh sees the shell, the cavity and the outside as
    groups of their own, and both spheres as interfaces."""
    shell = write_shell(tmp_path / "shell.obj", 3)
    msh, report_path = tmp_path / "shell.msh", tmp_path / "shell.json"
    dcmesh("tet", shell, "-o", msh, "--region", "both", "--regions", "nested",
           "--max-level", "4", "--report", report_path)
    report = json.loads(report_path.read_text())
    groups = read_groups(msh)
    regions = {r["name"]: r["elements"] for r in report["regions"]}
    assert set(regions) == {"region_1", "region_2", "exterior"}, regions
    for name, elements in regions.items():
        assert groups[name] == (3, elements), (name, groups)
    for name in ["interface_1", "interface_2", "box"]:
        assert groups[name][0] == 2 and groups[name][1] > 0, (name, groups)


def poisson_error(tmp_path, ball, max_size):
    """L2 error of P1 for -Δu = 1 on the meshed ball with u = 0 on the `interface` boundary
    (found by name), against u = (1 - r²)/6."""
    meshio = pytest.importorskip("meshio")
    skfem = pytest.importorskip("skfem")
    from skfem.helpers import dot  # noqa: F401  (skfem's forms need it importable)
    from skfem.io.meshio import from_meshio
    from skfem.models.poisson import laplace, unit_load

    msh = tmp_path / f"ball_{max_size}.msh"
    # --max-level 3 keeps the size function from refining the boundary beyond the level that
    # max-size sets (the default level 6 leaves the mesh near the sphere the same for all
    # three sizes): max-size then sets the cell size everywhere.
    dcmesh("tet", ball, "-o", msh, "--max-size", max_size, "--max-level", 3, "--quiet")
    mesh = from_meshio(meshio.read(msh))
    assert "interface" in mesh.boundaries, sorted(mesh.boundaries or {})
    basis = skfem.Basis(mesh, skfem.ElementTetP1(), intorder=4)
    a, b = skfem.asm(laplace, basis), skfem.asm(unit_load, basis)
    fixed = basis.get_dofs("interface")
    u = skfem.solve(*skfem.condense(a, b, D=fixed))

    @skfem.Functional
    def squared_error(w):
        r2 = w.x[0] ** 2 + w.x[1] ** 2 + w.x[2] ** 2
        return (w["u"] - (1 - r2) / 6) ** 2

    return float(np.sqrt(squared_error.assemble(basis, u=basis.interpolate(u)))), mesh.t.shape[1]


def test_poisson_error_falls_as_max_size_halves(tmp_path):
    ball = icosphere(tmp_path / "ball.obj", 5)
    results = [poisson_error(tmp_path, ball, h) for h in (0.4, 0.2, 0.1)]
    errors = [e for e, _ in results]
    print("P1 L2 errors for --max-size 0.4, 0.2, 0.1:", errors, "tets:", [n for _, n in results])
    assert errors[0] / errors[2] >= 3.5, errors
    assert errors[0] > errors[1] > errors[2], errors
