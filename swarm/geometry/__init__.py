"""Pure geometry shared by the world and the planners: distances to shapes (and, for worlds with maps and
range sensors, distance fields and ray casting). No I/O, numpy only."""
