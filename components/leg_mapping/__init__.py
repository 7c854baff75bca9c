"""The leg mapping: the CPG's shaped signals to joint references, the paper's joint-space mapping or straight
strokes by inverse kinematics (`equations.py`)."""
