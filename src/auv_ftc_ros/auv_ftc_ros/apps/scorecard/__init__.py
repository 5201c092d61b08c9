"""``auv-ftc scorecard``: one command judges a controller over a fixed, versioned battery of
conditions (``battery``), each cell a campaign (``run``), its numbers against the battery's
envelopes (``judge``), written as JSON, Markdown and one self-contained HTML page (``report``).
See docs/scorecard.md.
"""
