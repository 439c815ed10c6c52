"""
Stand-in for the ``ros2`` CLI of a ROS 2 Jazzy install: only ``ros2 run``.

It runs an executable the way ros2run 0.32 (Jazzy) does: found in
``<prefix>/lib/<package>/`` through the ament index, started as a child process
(``subprocess.Popen``), SIGINT and SIGTERM passed on to it, waited for, and its return code
returned (negative when a signal killed it; the CLI then exits with 256 - N). A SIGKILL to
this process is not passed on: the child keeps running.
"""

import os
import signal
import subprocess
import sys

from ament_index_python.packages import get_package_prefix, PackageNotFoundError


def run(package: str, executable: str, argv: list) -> int:
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        print(f"Package '{package}' not found", file=sys.stderr)
        return 1
    path = os.path.join(prefix, 'lib', package, executable)
    if not os.access(path, os.X_OK):
        print('No executable found', file=sys.stderr)
        return 1
    child = subprocess.Popen([path, *argv])

    def pass_on(signum, _frame):
        if child.poll() is None:
            child.send_signal(signum)
    signal.signal(signal.SIGINT, pass_on)
    signal.signal(signal.SIGTERM, pass_on)
    child.wait()
    if child.returncode < 0:
        print('[ros2run]:', signal.strsignal(-child.returncode))
    elif child.returncode > 0:
        print('[ros2run]:', f'Process exited with failure {child.returncode}')
    return child.returncode


def main() -> int:
    if len(sys.argv) < 4 or sys.argv[1] != 'run':
        print('ros2 (stand-in): only `ros2 run <package> <executable> [args...]`',
              file=sys.stderr)
        return 2
    return run(sys.argv[2], sys.argv[3], sys.argv[4:])


if __name__ == '__main__':
    sys.exit(main())
