"""The command line: ``python -m suspension`` and the ``suspension`` script (``cli.main``)."""

import gc
import os
import sys


def main() -> int:
    # The command line never renders with MuJoCo (the 3-D view is Rerun's), and unless told not to,
    # importing MuJoCo loads GLFW: 0.04 s of every command. A value the user set wins.
    os.environ.setdefault("MUJOCO_GL", "disable")
    from .cli import main as cli_main

    try:
        code = cli_main()
    except RuntimeError as exc:  # MuJoCo's import refuses a MUJOCO_GL it does not know
        if "MUJOCO_GL" not in str(exc):
            raise
        print(f"suspension: environment variable MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} is not one MuJoCo "
              "accepts (disable, egl, osmesa, glx or glfw on Linux); unset it: the command line does not render "
              "with MuJoCo", file=sys.stderr)
        return 2
    # Python's exit runs full garbage collections over every object left, and numba and LLVM leave
    # hundreds of thousands: 0.15-0.2 s of every command. The command's files are closed and its
    # threads and child processes joined by now, so the walk would only free memory that the
    # process hands back to the system as it ends.
    gc.freeze()
    return code


if __name__ == "__main__":
    sys.exit(main())
