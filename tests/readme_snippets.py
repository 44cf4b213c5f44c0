"""Run every ```python block of a Markdown file, in order, in one namespace (README snippets).

    python tests/readme_snippets.py README.md

Blocks run in a temporary working directory with ``MARINE_RL_MODELS`` pointing at the
checkout's ``models/``, so a snippet that loads a shipped model by name works from anywhere.
"""

import os
import re
import sys
import tempfile
from pathlib import Path


def snippets(markdown: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", markdown, flags=re.S)


def main(path: str) -> None:
    readme = Path(path).resolve()
    os.environ.setdefault("MARINE_RL_MODELS", str(readme.parent / "models"))
    blocks = snippets(readme.read_text())
    namespace: dict = {}
    cwd = Path.cwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            for i, code in enumerate(blocks):
                exec(compile(code, f"{readme.name}[python block {i}]", "exec"), namespace)
        finally:
            os.chdir(cwd)
    print(f"{len(blocks)} README python blocks ran")


if __name__ == "__main__":
    main(sys.argv[1])
