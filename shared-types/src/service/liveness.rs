//! Whether the peers of a process are alive, from the node list.

use super::*;

/// What the node list says about the nodes of one name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveness {
    /// At least one node of that name is alive.
    Alive,
    /// None is alive; at least one is dead (its process ended without removing it).
    Dead,
    /// No node of that name, and no node whose name could not be read.
    Absent,
    /// None is alive or dead, but some node's name could not be read (half created, or no
    /// permission): it may be this one.
    Unknown,
}

impl Liveness {
    /// Combines two instances of the same name: alive wins, then dead, then unknown.
    fn merge(self, other: Liveness) -> Liveness {
        use Liveness::*;
        match (self, other) {
            (Alive, _) | (_, Alive) => Alive,
            (Dead, _) | (_, Dead) => Dead,
            (Unknown, _) | (_, Unknown) => Unknown,
            _ => Absent,
        }
    }
}

/// The liveness of the nodes named `names` in the run of `config`, in the same order, from
/// one `Node::list` (a few directory reads; well under a millisecond for a run's handful of
/// nodes). `None` when the node list cannot be read.
pub fn liveness_of<const N: usize>(config: &Config, names: [&str; N]) -> Option<[Liveness; N]> {
    let mut out = [Liveness::Absent; N];
    let node_dir = ice_path_to_std(&config.global.node_dir());
    if !node_dir.exists() {
        return Some(out);
    }
    Node::<ipc::Service>::list(config, |state| {
        let (name, l) = match &state {
            NodeState::Alive(v) => (
                v.details().as_ref().map(|d| d.name().to_string()),
                Liveness::Alive,
            ),
            NodeState::Dead(v) => (
                v.details().as_ref().map(|d| d.name().to_string()),
                Liveness::Dead,
            ),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => (None, Liveness::Unknown),
        };
        match name {
            Some(n) => {
                for (i, want) in names.iter().enumerate() {
                    if n == *want {
                        out[i] = out[i].merge(l);
                    }
                }
            }
            None => {
                for o in out.iter_mut() {
                    *o = o.merge(Liveness::Unknown);
                }
            }
        }
        CallbackProgression::Continue
    })
    .ok()?;
    Some(out)
}
