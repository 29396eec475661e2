"""Write the example URDF arms of this folder (run: .venv/bin/python examples/generate_urdfs.py).

Every link is a uniform cylinder along its x axis. The files are committed; the texts come from
``passivearm.models.chain.EXAMPLE_ARMS``, so this script only writes them out again.
"""

from __future__ import annotations

import pathlib

from passivearm.models.chain import EXAMPLE_ARMS

HERE = pathlib.Path(__file__).resolve().parent


def main() -> None:
    for name, text in EXAMPLE_ARMS.items():
        (HERE / name).write_text(text, encoding="utf-8")
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main()
