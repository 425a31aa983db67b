//! Result folders on disk: what a folder holds and which files derive from it ([`layout`]),
//! Parquet tables with a unit on every column ([`write`](mod@write)), and the one reader of them
//! ([`read`]).

pub mod layout;
pub mod read;
pub mod write;
