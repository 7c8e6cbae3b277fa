"""The process supervisor: python -m dexr_ros.bringup starts, watches, restarts and stops
the graph's node processes (bringup.py), each with its params file (params.py)."""
