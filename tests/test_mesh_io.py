import warnings

import meshio
import numpy as np
import pytest
from skfem import MeshLine1

from skfem_reissner.mesh.files import load_mesh, save_mesh
from skfem_reissner.mesh.meshes import arc_mesh, helix_mesh, polyline_mesh, validate_line_mesh

# Points are numbered out of chain order, point 7 is unused, the cells are
# listed out of order and cell 2 is reversed.  Chain: 1 - 3 - 2 - 5 - 4 - 6.
GMSH22 = """$MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
3
0 10 "clamp"
1 1 "left"
1 2 "right"
$EndPhysicalNames
$Nodes
7
1 0.0 0.0 0.0
2 2.0 0.5 0.25
3 1.0 0.1 -0.5
4 4.0 1.5 1.0
5 3.0 1.0 0.75
6 5.0 2.0 1.5
7 9.0 9.0 9.0
$EndNodes
$Elements
6
1 15 2 10 1 1
2 1 2 1 1 1 3
3 1 2 1 1 2 3
4 1 2 2 2 5 4
5 1 2 1 1 2 5
6 1 2 2 2 4 6
$EndElements
"""

CHAIN22 = np.array(
    [[0.0, 0.0, 0.0], [1.0, 0.1, -0.5], [2.0, 0.5, 0.25], [3.0, 1.0, 0.75],
     [4.0, 1.5, 1.0], [5.0, 2.0, 1.5]]
).T


@pytest.fixture
def gmsh22(tmp_path):
    path = tmp_path / "hand.msh"
    path.write_text(GMSH22)
    return path


def check(m):
    assert type(m) is MeshLine1
    validate_line_mesh(m)
    n = m.p.shape[1]
    np.testing.assert_array_equal(m.t, [np.arange(n - 1), np.arange(1, n)])
    assert m.facets[0, m.boundaries["start"]].tolist() == [0]
    assert m.facets[0, m.boundaries["end"]].tolist() == [n - 1]


def test_hand_written_gmsh22(gmsh22):
    m = load_mesh(gmsh22)
    check(m)
    np.testing.assert_array_equal(m.p, CHAIN22)
    assert sorted(m.subdomains) == ["left", "right"]
    assert m.subdomains["left"].tolist() == [0, 1, 2]
    assert m.subdomains["right"].tolist() == [3, 4]
    # physical point -> named boundary at node 0
    assert m.facets[0, m.boundaries["clamp"]].tolist() == [0]


def test_subdomain_selection(gmsh22):
    m = load_mesh(gmsh22, subdomain="right")
    check(m)
    np.testing.assert_array_equal(m.p, CHAIN22[:, 3:])
    assert list(m.subdomains) == ["right"]
    assert m.subdomains["right"].tolist() == [0, 1]
    assert "clamp" not in m.boundaries
    m = load_mesh(gmsh22, subdomain="left")
    np.testing.assert_array_equal(m.p, CHAIN22[:, :4])
    with pytest.raises(ValueError, match=r"subdomain 'middle' not found; available: \['left'"):
        load_mesh(gmsh22, subdomain="middle")


def test_gmsh41_written_by_meshio(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0.5, 0.2], [2, 1, 0.3], [3, 1, 1.0], [4, 2, 1.0]], float)
    cells = [("line", np.array([[0, 1], [1, 2]])), ("line", np.array([[3, 4], [2, 3]]))]
    mio = meshio.Mesh(
        pts,
        cells,
        point_data={"gmsh:dim_tags": np.array([[1, 1], [1, 1], [1, 1], [1, 2], [1, 2]])},
        cell_data={
            "gmsh:physical": [np.array([5, 5]), np.array([7, 7])],
            "gmsh:geometrical": [np.array([1, 1]), np.array([2, 2])],
        },
        field_data={"left": np.array([5, 1]), "right": np.array([7, 1])},
    )
    path = tmp_path / "meshio41.msh"
    meshio.write(path, mio, file_format="gmsh", binary=False)
    assert path.read_text().startswith("$MeshFormat\n4.1")
    m = load_mesh(path)
    check(m)
    np.testing.assert_array_equal(m.p, pts.T)
    assert m.subdomains["left"].tolist() == [0, 1]
    assert m.subdomains["right"].tolist() == [2, 3]


@pytest.mark.parametrize(
    ("suffix", "fmt"), [(".msh", None), (".msh", "gmsh22"), (".msh", "gmsh"), (".vtu", None)]
)
def test_round_trip(tmp_path, suffix, fmt):
    m = helix_mesh(1.3, 0.7, 1.75, 21, axis=(0, 1, 1), center=(0.1, 0.2, 0.3), radial=(1, 0, 0))
    m = m.with_subdomains({
        "lower": np.arange(0, 8),
        "upper": np.arange(12, 21),
    })
    path = save_mesh(m, tmp_path / f"helix{suffix}", file_format=fmt)
    if fmt == "gmsh":
        assert path.read_text().startswith("$MeshFormat\n4.1")
    elif suffix == ".msh":
        assert path.read_text().startswith("$MeshFormat\n2.2")
    m2 = load_mesh(path)
    check(m2)
    np.testing.assert_array_equal(m2.p, m.p)  # all three coordinates, exactly
    assert np.ptp(m2.p, axis=1).min() > 0.5
    assert sorted(m2.subdomains) == ["lower", "upper"]
    for name in ("lower", "upper"):
        assert m2.subdomains[name].tolist() == m.subdomains[name].tolist()


def test_round_trip_without_subdomains(tmp_path):
    m = arc_mesh(1.0, 2 * np.pi, 10)  # closed ring, separate end nodes
    for name in ("ring.msh", "ring.vtu"):
        m2 = load_mesh(save_mesh(m, tmp_path / name))
        check(m2)
        np.testing.assert_array_equal(m2.p, m.p)
        assert not m2.subdomains


def test_overlapping_subdomains(tmp_path):
    m = arc_mesh(1.0, 1.0, 6).with_subdomains({"a": np.arange(0, 4), "b": np.arange(3, 6)})
    with pytest.raises(ValueError, match="element 3 is in subdomains 'a' and 'b'"):
        save_mesh(m, tmp_path / "x.msh")
    m2 = load_mesh(save_mesh(m, tmp_path / "x.vtu"))
    assert m2.subdomains["a"].tolist() == [0, 1, 2, 3]
    assert m2.subdomains["b"].tolist() == [3, 4, 5]


def test_vtu_cell_sets_and_integer_tags(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 1], [2, 0, 2], [3, 1, 2]], float)
    cells = [("line", np.array([[2, 3], [1, 2], [0, 1]]))]
    mio = meshio.Mesh(pts, cells, cell_sets={"a": [np.array([1, 2])], "b": [np.array([0])]})
    path = tmp_path / "sets.vtu"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meshio.write(path, mio)
    m = load_mesh(path)
    check(m)
    np.testing.assert_array_equal(m.p, pts.T)
    assert m.subdomains["a"].tolist() == [0, 1]
    assert m.subdomains["b"].tolist() == [2]

    mio = meshio.Mesh(pts, cells, cell_data={"CellEntityIds": [np.array([4, 4, 9])]})
    meshio.write(path, mio)
    m = load_mesh(path)
    assert m.subdomains["CellEntityIds:4"].tolist() == [1, 2]
    assert m.subdomains["CellEntityIds:9"].tolist() == [0]


def test_skfem_saved_file(tmp_path):
    m = polyline_mesh([[0, 0, 0], [1, 2, 3], [2, 2, 5], [3, 0, 4]])
    m = m.with_subdomains({"mid": np.array([1])})
    path = tmp_path / "skfem.vtu"
    m.save(path)
    m2 = load_mesh(path)
    np.testing.assert_array_equal(m2.p, m.p)
    assert m2.subdomains["mid"].tolist() == [1]


def test_orientation_follows_most_cells(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 1], [3, 0, 3]], float)
    # the chain 3 - 2 - 1 - 0 is stored that way by two cells of three
    cells = [("line", np.array([[3, 2], [1, 2], [1, 0]]))]
    path = tmp_path / "o.vtu"
    meshio.write(path, meshio.Mesh(pts, cells))
    m = load_mesh(path)
    np.testing.assert_array_equal(m.p, pts[::-1].T)


def test_closed_loop_is_opened(tmp_path):
    pts = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0.5], [0, -1, 0]], float)
    cells = [("line", np.array([[0, 1], [1, 2], [2, 3], [3, 0]]))]
    path = tmp_path / "loop.msh"
    meshio.write(path, meshio.Mesh(pts, cells), file_format="gmsh22", binary=False)
    m = load_mesh(path)
    check(m)
    assert m.p.shape == (3, 5)
    np.testing.assert_array_equal(m.p[:, -1], m.p[:, 0])
    np.testing.assert_array_equal(m.p[:, :4], pts.T)


def write_cells(tmp_path, pts, conn, name="bad.vtu"):
    path = tmp_path / name
    meshio.write(path, meshio.Mesh(np.asarray(pts, float), [("line", np.asarray(conn))]))
    return path


def test_errors(tmp_path):
    pts = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [1, 1, 0], [5, 5, 5], [6, 5, 5]]
    with pytest.raises(ValueError, match="point 1 is shared by 3 line cells"):
        load_mesh(write_cells(tmp_path, pts, [[0, 1], [1, 2], [1, 4]]))
    with pytest.raises(ValueError, match="2 disconnected pieces"):
        load_mesh(write_cells(tmp_path, pts, [[0, 1], [1, 2], [5, 6]]))
    with pytest.raises(ValueError, match="line cell 1 joins point 2 to itself"):
        load_mesh(write_cells(tmp_path, pts, [[0, 1], [2, 2]]))
    with pytest.raises(ValueError, match="line cells 0 and 1 join the same points"):
        load_mesh(write_cells(tmp_path, pts, [[0, 1], [1, 0]]))
    dup = [[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0]]
    with pytest.raises(ValueError, match=r"line cell 1 \(points 1 -> 2\) has zero length"):
        load_mesh(write_cells(tmp_path, dup, [[0, 1], [1, 2], [2, 3]]))
    nan = [[0, 0, 0], [1, np.nan, 0], [2, 0, 0]]
    with pytest.raises(ValueError, match="point 1 has a non-finite coordinate"):
        load_mesh(write_cells(tmp_path, nan, [[0, 1], [1, 2]]))
    tri = tmp_path / "tri.vtu"
    meshio.write(tri, meshio.Mesh(np.eye(3), [("triangle", np.array([[0, 1, 2]]))]))
    with pytest.raises(ValueError, match="no 2-node 'line' cells"):
        load_mesh(tri)
    garbage = tmp_path / "garbage.msh"
    garbage.write_text("not a mesh\n")
    with pytest.raises(ValueError, match="cannot read"):
        load_mesh(garbage)
    with pytest.raises(ValueError, match="unknown mesh file suffix"):
        load_mesh(tmp_path / "mesh.unknown-suffix")


def test_disconnected_pieces_with_subdomain(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [5, 5, 5], [6, 5, 5]], float)
    mio = meshio.Mesh(
        pts,
        [("line", np.array([[0, 1], [1, 2], [3, 4]]))],
        cell_data={"skfem:s:long": [np.array([1, 1, 0])]},
    )
    path = tmp_path / "two.vtu"
    meshio.write(path, mio)
    with pytest.raises(ValueError, match="subdomain="):
        load_mesh(path)
    m = load_mesh(path, subdomain="long")
    np.testing.assert_array_equal(m.p, pts[:3].T)
