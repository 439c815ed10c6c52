"""
Stand-in for launch_testing's pytest plugin.

(every ROS 2 Jazzy install registers one by entry point): the hook with launch_testing's signature,
whose ``path`` argument pytest 9's hookspec no longer has, so pytest 9 refuses to start while the
plugin is loaded.
"""


def pytest_pycollect_makemodule(path, parent):
    return None
