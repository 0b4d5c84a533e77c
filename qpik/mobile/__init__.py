"""Mobile bases: planar base joints, polar coordinates to a goal, the polar-controller baseline."""
