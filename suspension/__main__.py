"""The command line: ``python -m suspension`` and the ``suspension`` script (``cli.main``)."""

import os
import sys


def main() -> int:
    # The command line never renders with MuJoCo (the 3-D view is Rerun's), and unless told not to,
    # importing MuJoCo loads GLFW: 0.04 s of every command. A value the user set wins.
    os.environ.setdefault("MUJOCO_GL", "disable")
    from .cli import main as cli_main

    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
