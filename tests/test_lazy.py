"""Names exported by a package and imported on first use (imekf.lazy)."""

import math
import sys

import pytest

from imekf.lazy import lazy_names


def test_a_name_comes_from_its_module_when_first_asked_for(tmp_path, monkeypatch):
    (tmp_path / "imekf_lazy_probe.py").write_text("def answer():\n    return 42\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    namespace = {"__name__": "pkg", "local": 1}
    getattr_, dir_ = lazy_names("pkg", {"sqrt": "math", "answer": "imekf_lazy_probe"},
                                namespace)
    assert getattr_("sqrt") is math.sqrt
    assert "imekf_lazy_probe" not in sys.modules
    assert getattr_("answer")() == 42 and "imekf_lazy_probe" in sys.modules
    assert dir_() == sorted(["__name__", "local", "sqrt", "answer"])
    with pytest.raises(AttributeError, match="module 'pkg' has no attribute 'cos'"):
        getattr_("cos")
    monkeypatch.delitem(sys.modules, "imekf_lazy_probe")


def test_the_packages_export_their_names_lazily():
    import imekf
    import imekf.io
    import imekf.logs
    from imekf.io.tables import write_table
    from imekf.logs.log_format import LogFormat
    from imekf.logs.reading import read_log

    assert imekf.read_log is read_log is imekf.logs.read_log
    assert imekf.io.write_table is write_table and imekf.logs.LogFormat is LogFormat
    assert set(imekf.logs.__all__) <= set(dir(imekf.logs))
