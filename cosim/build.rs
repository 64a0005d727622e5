//! Stamps the build with its git commit (`COSIM_GIT_COMMIT`, written into `shard.json` and `campaign.json`).

include!("../build-support/git_commit.rs");

fn main() {
    stamp_git_commit("COSIM_GIT_COMMIT");
}
