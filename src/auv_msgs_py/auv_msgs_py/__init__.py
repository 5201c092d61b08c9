"""The topic and message contract of the auv-ftc node graph (see docs/interfaces.md)."""
