//! The world the methods move disks in: plane geometry, the periodic bed and
//! its grid, the seeded release sequence, and a vertical fall onto the bed.

pub mod bed;
pub mod fall;
pub mod geometry;
pub mod grid;
pub mod release;
