"""The arm: robot model, closed-loop IK, the joint path q(s), joint limits, FK helpers."""
