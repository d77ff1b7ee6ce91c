//! Empty: a build script only so that the build-dependencies (host features) count.
fn main() {}
