//! The policy file: a trained network with what it was trained for.
//!
//! ```json
//! {"format": "brickplan-policy", "version": 1, "network": "paper",
//!  "shape": "lever", "size": [8, 3, 5], "library": [2, 3, …], "mask": "full",
//!  "actions": 1920, "trained_steps": 51200, "lookahead": false,
//!  "params": [{"name": "conv1.w", "len": 2000, "f32le_base64": "…"}, …]}
//! ```
//!
//! The generalist (`"network": "generalist"`) has no `size` or `actions`: it
//! serves any workspace; instead `"features"` names its input width, and
//! `shape` names the training set.
//!
//! `lookahead` (absent: `false`) says the policy was trained with the
//! dead-end lookahead and deploys with it (`brickplan train --lookahead`).
//!
//! Weights are little-endian f32 in base64 (a JSON number per weight would
//! triple the size). A reader rejects another format or version, a network
//! it does not know, and tensors of the wrong length, naming the field.

use base64::Engine;
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::grid::Dims;
use crate::learn::features::FEATURES;
use crate::learn::network::{GeneralistNet, Network, NetworkKind, Policy};
use crate::learn::paper_net::PaperNet;
use crate::mask::Mask;

/// The format tag.
pub const FORMAT: &str = "brickplan-policy";
/// The version this build writes and reads.
pub const VERSION: u64 = 1;

/// The paper network's parameter names, in [`PaperNet::params`] order.
pub const PARAM_NAMES: [&str; 12] = [
    "conv1.w", "conv1.b", "conv2.w", "conv2.b", "fc1.w", "fc1.b", "fc2.w", "fc2.b", "pi.w", "pi.b",
    "v.w", "v.b",
];

/// The generalist's parameter names, in its `params` order.
pub const GENERALIST_PARAM_NAMES: [&str; 8] = [
    "fc1.w", "fc1.b", "fc2.w", "fc2.b", "pi.w", "pi.b", "v.w", "v.b",
];

/// What a policy was trained for.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyMeta {
    /// The shape's name (the training set's, for the generalist).
    pub shape: String,
    /// The library's brick ids, in library order (the action space's kinds).
    pub library: Vec<u32>,
    /// The mask used in training (`None`: vanilla RL, written `"none"`).
    pub mask: Option<Mask>,
    /// Environment steps trained.
    pub trained_steps: u64,
    /// Trained, and so deployed, with the dead-end lookahead (beyond the
    /// paper: actions after which a target cell can no longer be filled are
    /// passed by).
    pub lookahead: bool,
}

fn names(policy: &Policy) -> &'static [&'static str] {
    match policy {
        Policy::Paper(_) => &PARAM_NAMES,
        Policy::Generalist(_) => &GENERALIST_PARAM_NAMES,
    }
}

/// The policy document of `policy`.
pub fn write_policy(policy: &mut Policy, meta: &PolicyMeta) -> Value {
    let b64 = base64::engine::general_purpose::STANDARD;
    let names = names(policy);
    let mut doc = json!({
        "format": FORMAT,
        "version": VERSION,
        "network": policy.name(),
        "shape": meta.shape,
        "library": meta.library,
        "mask": Mask::name_or_vanilla(meta.mask),
        "trained_steps": meta.trained_steps,
        "lookahead": meta.lookahead,
    });
    match policy {
        Policy::Paper(net) => {
            doc["size"] = json!([net.dims.x, net.dims.y, net.dims.z]);
            doc["actions"] = json!(net.actions);
        }
        Policy::Generalist(_) => doc["features"] = json!(FEATURES),
    }
    let params: Vec<Value> = policy
        .params()
        .iter()
        .zip(names)
        .map(|(p, name)| {
            let bytes: Vec<u8> = p.w.iter().flat_map(|v| v.to_le_bytes()).collect();
            json!({ "name": name, "len": p.w.len(), "f32le_base64": b64.encode(bytes) })
        })
        .collect();
    doc["params"] = Value::Array(params);
    doc
}

/// A list of unsigned 32-bit numbers; an error names the first bad entry.
fn u32_list(v: &Value, path: &str) -> Result<Vec<u32>> {
    let a = v
        .as_array()
        .ok_or_else(|| Error::format(path, "a list of numbers expected"))?;
    a.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_u64()
                .and_then(|x| u32::try_from(x).ok())
                .ok_or_else(|| Error::format(format!("{path}[{i}]"), "an unsigned number expected"))
        })
        .collect()
}

/// Reads a policy document.
pub fn read_policy(v: &Value) -> Result<(Policy, PolicyMeta)> {
    let field = |k: &str| v.get(k).ok_or_else(|| Error::format(k, "missing"));
    if field("format")?.as_str() != Some(FORMAT) {
        return Err(Error::format("format", format!("not a {FORMAT} file")));
    }
    let version = field("version")?.as_u64().unwrap_or(0);
    if version != VERSION {
        return Err(Error::format(
            "version",
            format!("version {version}; this build reads version {VERSION}"),
        ));
    }
    let params = field("params")?
        .as_array()
        .ok_or_else(|| Error::format("params", "a list expected"))?;
    let mut policy = match field("network")?.as_str().and_then(NetworkKind::parse) {
        Some(NetworkKind::Paper) => {
            let size = u32_list(field("size")?, "size")?;
            if size.len() != 3 {
                return Err(Error::format("size", "three numbers expected"));
            }
            let dims = Dims::new(size[0], size[1], size[2]).map_err(|e| e.at("size"))?;
            let actions = field("actions")?
                .as_u64()
                .and_then(|a| usize::try_from(a).ok())
                .ok_or_else(|| Error::format("actions", "a count expected"))?;
            // The network is built (allocated) only once the file's tensors
            // can hold it: `size` and `actions` are checked against the
            // weights the file carries, so a file cannot ask for more memory
            // than its own length.
            let carried: usize = params
                .iter()
                .map(|p| {
                    p["f32le_base64"]
                        .as_str()
                        .map_or(0, |b| b.len() / 4 * 3 / 4)
                })
                .sum();
            match PaperNet::param_count(dims, actions) {
                Some(n) if n <= carried => {}
                need => {
                    return Err(Error::format(
                        "actions",
                        format!(
                            "a {}×{}×{} network with {actions} actions has {} weights; the file \
                             carries {carried}",
                            dims.x,
                            dims.y,
                            dims.z,
                            need.map_or("more than 2^64".to_string(), |n| n.to_string())
                        ),
                    ));
                }
            }
            Policy::Paper(PaperNet::new(dims, actions, 0))
        }
        Some(NetworkKind::Generalist) => {
            if field("features")?.as_u64() != Some(FEATURES as u64) {
                return Err(Error::format(
                    "features",
                    format!("this build's generalist reads {FEATURES} features per action"),
                ));
            }
            Policy::Generalist(GeneralistNet::new(0))
        }
        _ => return Err(Error::format("network", "`paper` or `generalist` expected")),
    };
    let library = u32_list(field("library")?, "library")?;
    let meta = PolicyMeta {
        shape: v["shape"].as_str().unwrap_or_default().to_string(),
        library,
        mask: Mask::parse_or_vanilla(v["mask"].as_str().unwrap_or("full"))
            .map_err(|e| Error::format("mask", e))?,
        trained_steps: v["trained_steps"].as_u64().unwrap_or(0),
        lookahead: match v.get("lookahead") {
            None => false,
            Some(Value::Bool(b)) => *b,
            Some(_) => return Err(Error::format("lookahead", "true or false expected")),
        },
    };
    let b64 = base64::engine::general_purpose::STANDARD;
    let names = names(&policy);
    let network = policy.name();
    let mut slots = policy.params();
    if params.len() != slots.len() {
        return Err(Error::format(
            "params",
            format!(
                "{} tensors; the {network} network has {}",
                params.len(),
                slots.len()
            ),
        ));
    }
    for (i, (p, slot)) in params.iter().zip(slots.iter_mut()).enumerate() {
        let path = format!("params[{i}]");
        if p["name"].as_str() != Some(names[i]) {
            return Err(Error::format(
                path.as_str(),
                format!("expected {}", names[i]),
            ));
        }
        let bytes = b64
            .decode(p["f32le_base64"].as_str().unwrap_or_default())
            .map_err(|e| Error::format(path.as_str(), format!("bad base64: {e}")))?;
        if bytes.len() != slot.w.len() * 4 {
            return Err(Error::format(
                &path,
                format!(
                    "{} values for a tensor of {} (size and actions must match the network)",
                    bytes.len() / 4,
                    slot.w.len()
                ),
            ));
        }
        for (w, b) in slot.w.iter_mut().zip(bytes.chunks_exact(4)) {
            *w = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
    }
    drop(slots);
    Ok((policy, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_policy_round_trips_and_bad_files_are_named() {
        let d = Dims::new(3, 2, 2).unwrap();
        let mut net = Policy::Paper(PaperNet::new(d, 40, 9));
        let meta = PolicyMeta {
            shape: "s".into(),
            library: vec![2, 3],
            mask: Some(Mask::Full),
            trained_steps: 512,
            lookahead: true,
        };
        let doc = write_policy(&mut net, &meta);
        let (back, m) = read_policy(&doc).unwrap();
        assert_eq!(m, meta);
        assert_eq!(back, net);
        // A file written before the field: no lookahead; a wrong value is named.
        let mut old = doc.clone();
        old.as_object_mut().unwrap().remove("lookahead");
        assert!(!read_policy(&old).unwrap().1.lookahead);
        let mut wrong = doc.clone();
        wrong["lookahead"] = json!("yes");
        let e = read_policy(&wrong).unwrap_err().to_string();
        assert!(e.starts_with("lookahead"), "{e}");
        let mut wrong = doc.clone();
        wrong["version"] = json!(2);
        assert!(read_policy(&wrong)
            .unwrap_err()
            .to_string()
            .contains("version"));
        let mut wrong = doc.clone();
        wrong["actions"] = json!(39);
        let e = read_policy(&wrong).unwrap_err().to_string();
        assert!(e.contains("params[8]"), "{e}");
        let mut wrong = doc.clone();
        wrong["size"] = json!([3, "two", 2]);
        let e = read_policy(&wrong).unwrap_err().to_string();
        assert!(e.contains("size[1]"), "{e}");
        let mut wrong = doc.clone();
        wrong["format"] = json!("other");
        assert!(read_policy(&wrong).is_err());
        // Sizes a file cannot back are refused before anything is allocated
        // (these once aborted on a 512 GB allocation, or overflowed).
        for actions in [json!(41), json!(1_000_000_000u64), json!(u64::MAX)] {
            let mut huge = doc.clone();
            huge["actions"] = actions;
            let e = read_policy(&huge).unwrap_err().to_string();
            assert!(e.starts_with("actions: a 3×2×2 network with"), "{e}");
        }
        let mut huge = doc;
        huge["size"] = json!([128, 128, 128]);
        let e = read_policy(&huge).unwrap_err().to_string();
        assert!(e.contains("128×128×128"), "{e}");
    }

    #[test]
    fn the_paper_networks_weights_are_counted_without_building_it() {
        for (d, actions) in [((3, 2, 2), 40), ((8, 3, 5), 1920), ((1, 1, 1), 1)] {
            let dims = Dims::new(d.0, d.1, d.2).unwrap();
            let mut net = Policy::Paper(PaperNet::new(dims, actions, 1));
            let built: usize = net.params().iter().map(|p| p.w.len()).sum();
            assert_eq!(PaperNet::param_count(dims, actions), Some(built));
        }
    }

    #[test]
    fn a_generalist_round_trips_without_a_workspace() {
        let mut net = Policy::Generalist(GeneralistNet::new(4));
        let meta = PolicyMeta {
            shape: "train".into(),
            library: vec![10, 9],
            mask: None,
            trained_steps: 3,
            lookahead: false,
        };
        let doc = write_policy(&mut net, &meta);
        assert!(doc.get("size").is_none());
        let (back, m) = read_policy(&doc).unwrap();
        assert_eq!((back, m), (net, meta));
        let mut wrong = doc.clone();
        wrong["features"] = json!(FEATURES + 1);
        let e = read_policy(&wrong).unwrap_err().to_string();
        assert!(e.contains("features"), "{e}");
        let mut wrong = doc;
        wrong["network"] = json!("transformer");
        let e = read_policy(&wrong).unwrap_err().to_string();
        assert!(e.contains("network"), "{e}");
    }
}
