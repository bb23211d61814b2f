"""
Helpers of the test suite: paths, the nodes as processes and a probe, the suite's markers.

``paths`` (the repository, the shared data, a copy of the package for colcon), ``ros_helpers``
(a node as a process, a probe node in the test's process, the checks of a reference stream),
``markers`` (the suite's two parts and their checks); ``fuzz_client.py`` and
``stamp_publisher.py`` are scripts that tests start as processes.  Imported as ``support``
(``tests/`` is on the path, pytest.ini).
"""
