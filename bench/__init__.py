"""locomotion-bench: an RL benchmark suite for legged locomotion.

Data flows one way: registry + config -> train (run folder) -> evaluate (tidy
table) -> report (figures, tables).  Tuning drives train; CTO writes a buffer
that CTO-RL's train reads.
"""

__version__ = "0.1.0"
