//! MCAP logging (placeholder).
