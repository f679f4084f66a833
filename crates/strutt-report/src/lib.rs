//! strutt-report (under construction).
