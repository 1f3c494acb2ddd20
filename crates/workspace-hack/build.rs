//! Empty: present so that the crate's build-dependencies (host features) take part in the
//! feature resolution.
fn main() {}
