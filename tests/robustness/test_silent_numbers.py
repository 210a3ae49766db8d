"""Class 7 of issue 20 (the g2o part): a graph that names a vertex that cannot exist or defines
one twice is a one-line error at its line, not a failure inside GTSAM or a silent overwrite."""

from __future__ import annotations

import pytest

from seeknav.errors import BadInput
from seeknav.io.g2o import read_g2o

EDGE = "1 0 0 1 0 0 1 0 1"


@pytest.mark.parametrize(("text", "line", "field", "words"), [
    (f"VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 -5 {EDGE}\n", 2, "EDGE_SE2.j", "-5"),
    (f"VERTEX_SE2 -1 0 0 0\nEDGE_SE2 0 1 {EDGE}\n", 1, "VERTEX_SE2.id", "-1"),
    (f"VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1.5 {EDGE}\n", 2, "EDGE_SE2.j", "1.5"),
    (f"EDGE_SE2 0 1e300 {EDGE}\n", 1, "EDGE_SE2.j", "1e+300"),
    (f"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 0 5 5 0\nEDGE_SE2 0 1 {EDGE}\n", 3, "VERTEX_SE2.id",
     "defined twice (first on line 1)"),
])
def test_bad_vertex_ids_are_one_line_errors_at_their_line(tmp_path, text, line, field, words):
    path = tmp_path / "graph.g2o"
    path.write_text(text)
    with pytest.raises(BadInput) as err:
        read_g2o(path)
    assert err.value.line == line and err.value.field == field and words in str(err.value), str(err.value)


def test_a_good_graph_still_reads(tmp_path):
    path = tmp_path / "graph.g2o"
    path.write_text(f"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 {EDGE}\n")
    graph = read_g2o(path)
    assert sorted(graph.nodes) == [0, 1] and len(graph.edges) == 1
