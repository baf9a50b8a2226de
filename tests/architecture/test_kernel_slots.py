"""The kernels' slot constants are generated from their declarations, and the committed ones are current."""

from __future__ import annotations

import ast
import importlib

import pytest

from artmouth.kernels import layout

SOURCE = '''\
N_P = slot_count("P_", [
    ("A", "first"),
    ("B", "second"),
])
AFTER = 1
'''


def test_committed_slots_are_what_the_declarations_generate():
    assert layout.main(["--check"]) == 0, "run: python -m artmouth.kernels.layout"


@pytest.mark.parametrize("module", [m.removesuffix(".py") for m in layout.KERNEL_MODULES])
def test_each_declared_slot_is_its_index(module):
    mod = importlib.import_module(f"artmouth.kernels.{module}")
    text = (layout._HERE / f"{module}.py").read_text()
    decls = layout._declarations(ast.parse(text))
    assert decls
    for node, prefix, names in decls:
        target = node.targets[0]
        assert isinstance(target, ast.Name)  # slot_count's form: N = slot_count(...)
        count_name = target.id
        assert getattr(mod, count_name) == len(names)
        assert [getattr(mod, prefix + n) for n in names] == list(range(len(names)))


def test_generation_writes_then_rewrites_a_block():
    once = layout.regenerate(SOURCE)
    assert "P_A = 0\nP_B = 1\n# </slots P_>\nAFTER = 1\n" in once
    assert layout.regenerate(once) == once  # idempotent
    edited = once.replace('    ("B", "second"),\n', '    ("C", "inserted"),\n    ("B", "second"),\n')
    again = layout.regenerate(edited)
    assert "P_A = 0\nP_C = 1\nP_B = 2\n# </slots P_>" in again and again.count("# <slots P_>") == 1


def test_a_stale_block_is_reported(tmp_path, monkeypatch, capsys):
    stale = layout.regenerate(SOURCE).replace("P_B = 1", "P_B = 7")
    (tmp_path / "law.py").write_text(stale)
    monkeypatch.setattr(layout, "_HERE", tmp_path)
    monkeypatch.setattr(layout, "KERNEL_MODULES", ("law.py",))
    assert layout.main(["--check"]) == 1 and "stale: law.py" in capsys.readouterr().out
    assert (tmp_path / "law.py").read_text() == stale  # --check writes nothing
    assert layout.main([]) == 0 and "P_B = 1" in (tmp_path / "law.py").read_text()


def test_a_block_without_its_closing_line_is_refused():
    broken = layout.regenerate(SOURCE).replace("# </slots P_>\n", "")
    with pytest.raises(ValueError, match="no closing line"):
        layout.regenerate(broken)


def test_a_name_declared_twice_is_refused():
    with pytest.raises(ValueError, match="P_A declared twice"):
        layout.slot_count("P_", [("A", ""), ("B", ""), ("A", "")])
