"""Where the package finds its data: the ``conf/`` tree beside the package."""

from pathlib import Path

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
