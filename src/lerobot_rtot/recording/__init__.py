"""Recording through a LeRobot robot: takeover sessions (`record.py`), scripted demos and policy rollouts in
simulation (`demos.py`)."""
