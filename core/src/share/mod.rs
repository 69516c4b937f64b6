//! Shared worlds: the messages between a Strata server and its clients, capability links, and
//! the authority that applies everyone's edits in one order on the CPU. Pure logic: the server
//! (`strata-server`) adds the network and the database, the web page and the command line the
//! clients.

pub mod authority;
pub mod link;
pub mod protocol;
