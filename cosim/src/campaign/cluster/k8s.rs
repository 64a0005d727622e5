//! A campaign on Kubernetes: the manifests of `cosim campaign k8s`, written by pure functions
//! (not run here: there is no cluster on this machine).
//!
//! Kubernetes' equivalent of the Slurm array is an Indexed Job: `completions: N` pods, each
//! with its index in `JOB_COMPLETION_INDEX` (0 to N-1), at most `parallelism` at once; pod K
//! runs `cosim campaign /spec/spec.toml --out /data/<name>/shards/K --resume --shard K+1/N`
//! (cosim's shards are numbered from 1; `--resume` makes the pod that replaces a failed one
//! go on from the flights the failed one journaled). The spec
//! travels in a ConfigMap written into the same manifest (byte for byte); the shards and the
//! merged result lie on a PersistentVolumeClaim the pods share (ReadWriteMany, created by the
//! user). Kubernetes has no dependency between Jobs: the merge is a second manifest
//! (`--merge`), applied once `kubectl wait --for=condition=complete` has seen the first end.
//!
//! Every string is written as a JSON string, which YAML reads as the same string.

use std::path::PathBuf;

use clap::Args;

use super::slurm::{ScriptError, check_shards, parse_shards};

/// Default image of the pods.
pub const DEFAULT_IMAGE: &str = "pmpc-cosim:latest";
/// Default path of cosim in the image.
pub const DEFAULT_COSIM: &str = "/usr/local/bin/cosim";
/// Default name of the Job (and prefix of the merge Job and the ConfigMap).
pub const DEFAULT_NAME: &str = "cosim-campaign";
/// Default PersistentVolumeClaim of the shards and the result.
pub const DEFAULT_PVC: &str = "cosim-campaign-data";

/// Flags of `cosim campaign k8s`.
#[derive(Args, Debug, Clone)]
pub struct K8sCmd {
    /// The campaign spec (TOML); its text is put into the manifest's ConfigMap.
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// Shards: the Job's completions, each flying its share of the flights: integer in
    /// [1, the spec's number of flights].
    #[arg(long, value_name = "N", value_parser = parse_shards)]
    pub shards: u64,
    /// Pods at once: integer in [1, --shards]. Default: --shards.
    #[arg(long, value_name = "P", value_parser = parse_shards)]
    pub parallelism: Option<u64>,
    /// Print the merge Job (apply it once the shards' Job is complete) instead of the
    /// shards' ConfigMap and Job.
    #[arg(long)]
    pub merge: bool,
    /// Container image holding the cosim, plant, guidance and monitor binaries.
    #[arg(long, value_name = "IMAGE", default_value = DEFAULT_IMAGE)]
    pub image: String,
    /// Path of cosim in the image (absolute).
    #[arg(long = "cosim-bin", value_name = "FILE", default_value = DEFAULT_COSIM)]
    pub cosim_bin: String,
    /// Name of the Job: a DNS label of 1 to 40 characters of [a-z0-9-], starting and ending
    /// with a letter or a digit (the merge Job is <name>-merge, the ConfigMap <name>-spec).
    #[arg(long, value_name = "NAME", default_value = DEFAULT_NAME, value_parser = parse_name)]
    pub name: String,
    /// The PersistentVolumeClaim (ReadWriteMany) mounted at /data in every pod.
    #[arg(long, value_name = "CLAIM", default_value = DEFAULT_PVC, value_parser = parse_name)]
    pub pvc: String,
    /// CPUs requested by each shard's pod (also the shard's --jobs): integer in [1, 64].
    #[arg(long, value_name = "C", default_value_t = super::slurm::DEFAULT_CPUS,
          value_parser = clap::value_parser!(u32).range(1..=super::slurm::MAX_CPUS as i64))]
    pub cpus: u32,
    /// The program the mode `brought` flies, "PROGRAM ARGS...", as the pods see it: passed
    /// on to every shard (it wins over the spec's [campaign] guidance_exec).
    #[arg(long = "guidance-exec", value_name = "\"PROGRAM ARGS...\"")]
    pub guidance_exec: Option<String>,
    /// The shards' engine (`memory`, `processes`), passed on to every shard (it wins over
    /// the spec's [campaign] engine); `memory` only for a lockstep campaign of built-in modes.
    #[arg(long, value_name = "ENGINE", value_parser = crate::campaign::engine::parse_engine_flag)]
    pub engine: Option<crate::campaign::engine::Engine>,
}

/// The validated content of the manifests.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct K8sPlan {
    /// Job name.
    pub name: String,
    /// Number of shards (completions).
    pub shards: u64,
    /// Pods at once.
    pub parallelism: u64,
    /// Image.
    pub image: String,
    /// cosim's path in the image.
    pub cosim: String,
    /// The PersistentVolumeClaim.
    pub pvc: String,
    /// CPUs per shard.
    pub cpus: u32,
    /// The spec's text.
    pub spec_text: String,
    /// `--guidance-exec`, passed on to the shards.
    pub guidance_exec: Option<String>,
    /// `--engine`, passed on to the shards.
    pub engine: Option<crate::campaign::engine::Engine>,
}

impl K8sPlan {
    /// Checks `--shards` against the spec's number of flights and `--parallelism` against
    /// `--shards`.
    pub fn new(cmd: &K8sCmd, spec_text: String, flights: u64) -> Result<Self, ScriptError> {
        check_shards(cmd.shards, flights)?;
        let parallelism = cmd.parallelism.unwrap_or(cmd.shards);
        if parallelism > cmd.shards {
            return Err(ScriptError::Parallelism {
                parallelism,
                shards: cmd.shards,
            });
        }
        if !cmd.cosim_bin.starts_with('/') {
            return Err(ScriptError::Path {
                flag: "--cosim-bin",
                path: cmd.cosim_bin.clone(),
                why: "not an absolute path",
            });
        }
        Ok(K8sPlan {
            name: cmd.name.clone(),
            shards: cmd.shards,
            parallelism,
            image: cmd.image.clone(),
            cosim: cmd.cosim_bin.clone(),
            pvc: cmd.pvc.clone(),
            cpus: cmd.cpus,
            spec_text,
            guidance_exec: cmd.guidance_exec.clone(),
            engine: cmd.engine,
        })
    }
}

/// A YAML scalar: the JSON string of `s`.
fn q(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

/// The lines that say how the two manifests are used.
fn usage_comment(plan: &K8sPlan) -> String {
    format!(
        "# Written by `cosim campaign k8s`: the campaign in {n} shards as an Indexed Job.
#   cosim campaign k8s SPEC --shards {n} | kubectl apply -f -
#   kubectl wait --for=condition=complete --timeout=24h job/{name}
#   cosim campaign k8s SPEC --shards {n} --merge | kubectl apply -f -
#   kubectl wait --for=condition=complete --timeout=1h job/{name}-merge
# The result is in /data/{name}/merged on the claim {pvc} (ReadWriteMany).
",
        n = plan.shards,
        name = plan.name,
        pvc = plan.pvc,
    )
}

/// The volumes of a pod: the spec's ConfigMap and the data claim.
fn volumes(plan: &K8sPlan) -> String {
    format!(
        "          volumeMounts:
            - {{ name: spec, mountPath: \"/spec\", readOnly: true }}
            - {{ name: data, mountPath: \"/data\" }}
      volumes:
        - name: spec
          configMap: {{ name: {spec} }}
        - name: data
          persistentVolumeClaim: {{ claimName: {pvc} }}
",
        spec = q(&format!("{}-spec", plan.name)),
        pvc = q(&plan.pvc),
    )
}

/// The ConfigMap with the spec (a block scalar that keeps the text's final line breaks as
/// they are) and the Indexed Job of the shards.
pub fn shards_manifest(plan: &K8sPlan) -> String {
    let mut spec_block = String::new();
    for line in plan.spec_text.split_inclusive('\n') {
        spec_block.push_str("    ");
        spec_block.push_str(line);
    }
    if !plan.spec_text.ends_with('\n') {
        spec_block.push('\n');
    }
    // `|2+` keeps every final line break, `|2-` none (a spec without a final newline); the
    // explicit indentation allows a first line that starts with spaces.
    let chomp = if plan.spec_text.ends_with('\n') {
        '+'
    } else {
        '-'
    };
    let script = format!(
        "exec {cosim} campaign /spec/spec.toml --out \"/data/{name}/shards/$JOB_COMPLETION_INDEX\" --resume --shard \"$((JOB_COMPLETION_INDEX + 1))/{n}\" --jobs {cpus}{exec}{engine}",
        cosim = super::slurm::shell_quote(&plan.cosim),
        name = plan.name,
        n = plan.shards,
        cpus = plan.cpus,
        exec = super::slurm::guidance_exec_flag(plan.guidance_exec.as_deref()),
        engine = super::slurm::engine_flag(plan.engine),
    );
    format!(
        "{usage}apiVersion: v1
kind: ConfigMap
metadata:
  name: {spec_name}
data:
  spec.toml: |2{chomp}
{spec_block}---
apiVersion: batch/v1
kind: Job
metadata:
  name: {name}
spec:
  completionMode: Indexed
  completions: {n}
  parallelism: {p}
  backoffLimit: {backoff}
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: {image}
          command: [\"/bin/sh\", \"-c\", {script}]
          resources:
            requests: {{ cpu: \"{cpus}\" }}
{volumes}",
        usage = usage_comment(plan),
        spec_name = q(&format!("{}-spec", plan.name)),
        name = q(&plan.name),
        n = plan.shards,
        p = plan.parallelism,
        backoff = plan.shards,
        image = q(&plan.image),
        script = q(&script),
        cpus = plan.cpus,
        volumes = volumes(plan),
    )
}

/// The merge Job: every shard's folder, in order, into /data/<name>/merged.
pub fn merge_manifest(plan: &K8sPlan) -> String {
    let mut args = String::new();
    for k in 0..plan.shards {
        args.push_str(&format!(
            "            - {}\n",
            q(&format!("/data/{}/shards/{k}", plan.name))
        ));
    }
    format!(
        "{usage}apiVersion: batch/v1
kind: Job
metadata:
  name: {name}
spec:
  completions: 1
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: {image}
          command: [{cosim}, \"campaign\", \"merge\"]
          args:
{args}            - \"--out\"
            - {merged}
{volumes}",
        usage = usage_comment(plan),
        name = q(&format!("{}-merge", plan.name)),
        image = q(&plan.image),
        cosim = q(&plan.cosim),
        merged = q(&format!("/data/{}/merged", plan.name)),
        volumes = volumes(plan),
    )
}

/// Parses a Kubernetes name (a DNS label, short enough for the `-merge` and `-spec`
/// suffixes and the pods' own).
pub fn parse_name(s: &str) -> Result<String, NameError> {
    let b = s.as_bytes();
    let edge = |c: &u8| c.is_ascii_lowercase() || c.is_ascii_digit();
    let ok = (1..=40).contains(&b.len())
        && b.iter().all(|c| edge(c) || *c == b'-')
        && b.first().is_some_and(edge)
        && b.last().is_some_and(edge);
    if ok {
        Ok(s.to_string())
    } else {
        Err(NameError(s.to_owned()))
    }
}

/// A Kubernetes name that is not a short DNS label; holds the value given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "expected 1 to 40 characters of [a-z0-9-] starting and ending with a letter or a digit, got {0:?}"
)]
pub struct NameError(pub String);
