//! Seeded random problem instances (to be written).
