"""The applications, the top layer: the ``auv-ftc`` command line (``cli``), the SIL launcher
(``launcher/``), campaigns (``campaign/``), offline analysis (``analysis/``), benchmarks and the
parameter tools (``param_cli``, ``params_doc``). Nothing below imports them
(docs/architecture.md, held by test/test_layout.py).
"""
