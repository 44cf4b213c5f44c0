"""The README's Python snippets run as written (CI also runs them against the installed wheel)."""

import importlib.util
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_snippets_run(capsys):
    spec = importlib.util.spec_from_file_location(
        "readme_snippets", README.parent / "tests" / "readme_snippets.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(str(README))
    assert "README python blocks ran" in capsys.readouterr().out
    assert len(module.snippets(README.read_text())) >= 3
