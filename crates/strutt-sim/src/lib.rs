//! strutt-sim (under construction).
