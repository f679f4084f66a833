//! strutt-plot (under construction).
