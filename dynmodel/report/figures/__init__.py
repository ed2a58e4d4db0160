"""Matplotlib figures, one module per pipeline stage; each function returns a ``Figure``.

Figures take datasets or plain arrays and never import a pipeline stage, so that a report can be
drawn from files alone.
"""
