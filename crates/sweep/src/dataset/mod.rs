//! Result folders on disk: what a folder holds and which files derive from it ([`layout`]),
//! Parquet tables with a unit on every column ([`write`](mod@write), on the crate's one table
//! writer, `sink`, which alone completes a file atomically; a sweep's part files through it,
//! `part`), and the one reader of them ([`read`]).

pub(crate) mod layout;
pub(crate) mod part;
pub(crate) mod read;
pub(crate) mod sink;
pub(crate) mod write;
