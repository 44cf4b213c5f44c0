"""Envs from and for other libraries: mpe2 through TorchRL, and a PettingZoo view of ours."""

import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # mpe2 imports pygame, which greets
