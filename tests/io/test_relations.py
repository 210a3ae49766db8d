import pytest

from seeknav.errors import BadInput
from seeknav.io.relations import read_relations


def test_reads_the_kuemmerle_relations(data_dir):
    r = read_relations(data_dir / "laser" / "kuemmerle" / "intel.relations")
    assert len(r) == 2984 and r.expected.shape == (2984, 3)
    assert r.lines[0] == 1 and (r.t1 != r.t2).all()
    # the first relation of the file, field by field (x, y, yaw)
    assert r.expected[0].tolist() == pytest.approx([-0.05699, -0.12843, -1.68221])


@pytest.mark.parametrize("line, field, what", [
    ("1 2 0.5 0 0 0 0", None, "8 numbers"),
    ("1 2 0.5 oops 0 0 0 0", "y", "not a number"),
    ("1 2 0.5 0 0 0 0 nan", "yaw", "finite"),
    ("1 2 0.5 0 0.3 0 0 0", "z", "planar"),
    ("1 2 0.5 0 0 0.1 0 0", "roll", "planar"),
    ("1 1 0.5 0 0 0 0 0", "t2", "equals t1"),
])
def test_a_bad_relation_names_file_line_and_field(tmp_path, line, field, what):
    path = tmp_path / "bad.relations"
    path.write_text("# comment\n3 4 0 0 0 0 0 0\n" + line + "\n")
    with pytest.raises(BadInput) as info:
        read_relations(path)
    assert info.value.line == 3 and info.value.field == field and what in str(info.value)
    assert str(info.value).startswith(f"{path}:3:")


def test_a_file_without_relations_is_an_error(tmp_path):
    path = tmp_path / "empty.relations"
    path.write_text("# nothing\n\n")
    with pytest.raises(BadInput, match="no relation"):
        read_relations(path)
