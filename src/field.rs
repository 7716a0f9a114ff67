//! Field and coil-current schedules (to be written).
