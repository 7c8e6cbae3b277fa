"""In-process training on the core: the TD3 family and its populations (train), EIPO
(onpolicy), run directories and checkpoints (runio), and what host a run ran on (host)."""
