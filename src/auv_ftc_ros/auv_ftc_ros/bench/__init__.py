"""The instruments: ``auv-ftc bench`` (:mod:`.cli` its parser, :mod:`.sim`, :mod:`.sil`,
:mod:`.campaign` its commands) and what only they use: the bare graph the lock-step graph is
measured against (:mod:`.bare_graph`), the numpy call counter of ``bench campaign --breakdown``
(:mod:`.numpy_calls`), the recorder's load generator (:mod:`.load_publisher`).

A wing of its own above the product (docs/architecture.md): it may import every layer but the
nodes, and no product module imports it except the CLI, which registers its parser.
"""
