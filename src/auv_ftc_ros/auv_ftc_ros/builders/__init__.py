"""What the nodes and the applications build with: scenario files and their lookup
(``scenario``), the nodes' parameter tables (``node_params``), the controller plug-ins found by
name (``plugins``, ``builtin_controllers``), the offline closed loop of a scenario (``offline``)
and the bag format (``recording/``). Imports the core and the contract, never a node or an
application (docs/architecture.md).
"""
