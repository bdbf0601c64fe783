"""The ``homview`` command of a wheel install: the Rust program itself, shipped in the wheel as
``homview/bin/homview`` (scripts/build_wheel.sh puts it there), run with the same arguments."""

import os
import sys
from pathlib import Path


def main():
    exe = Path(__file__).resolve().parent / "bin" / "homview"
    if not exe.is_file():
        sys.stderr.write(
            "homview: this install has no command-line program (a source build of the Python "
            "package); build the wheel with scripts/build_wheel.sh, or the program with "
            "`cargo build --release`\n"
        )
        return 127
    # The process becomes the program: its exit status, signals and output are the command's.
    os.execv(str(exe), [str(exe)] + sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
