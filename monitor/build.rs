//! Stamps the build with its git commit (`MONITOR_GIT_COMMIT`, written into `summary.json`).

include!("../build-support/git_commit.rs");

fn main() {
    stamp_git_commit("MONITOR_GIT_COMMIT");
}
