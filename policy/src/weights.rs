//! Weights as safetensors, with a version, and stable parameter identities.
//!
//! Parameters get identities derived from their module path, so a network rebuilt from the
//! same configuration has the same ids: optimizer state saved against them (a checkpoint)
//! applies to the rebuilt network, and weights load by name.

use burn::module::{Module, ModuleMapper, Param, ParamId};
use burn::prelude::*;
use burn::store::{ModuleSnapshot, SafetensorsStore};

use crate::config::NetConfig;
use crate::model::ActorCritic;

/// Metadata key holding the weights version.
pub const VERSION_KEY: &str = "platoltl.version";
/// Metadata key holding the network configuration (JSON).
pub const CONFIG_KEY: &str = "platoltl.config";

/// 64-bit FNV-1a, a fixed hash so ids do not depend on the process.
fn fnv1a(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

struct StableIds {
    path: Vec<String>,
}

impl StableIds {
    fn id(&self) -> ParamId {
        ParamId::from(fnv1a(&self.path.join(".")))
    }
}

impl ModuleMapper for StableIds {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let (_, tensor, mapper) = param.consume();
        Param::from_mapped_value(self.id(), tensor, mapper)
    }
}

/// Gives every parameter the id of its module path.
pub fn with_stable_ids<M: Module>(module: M) -> M {
    module.map(&mut StableIds { path: Vec::new() })
}

/// Held from seeding burn's random source to the last initial draw. The source is one per
/// process, so without it a network built in one thread takes draws meant for another's (test
/// threads did; embedded actors receiving their first weights build theirs at once) and a seed
/// no longer fixes the weights.
static SEEDED_BUILD: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A freshly initialised network with stable ids; `seed` fixes its weights, whatever other
/// threads build meanwhile.
pub fn build(config: &NetConfig, device: &Device, seed: u64) -> ActorCritic {
    build_seeded(device, seed, || ActorCritic::new(config, device))
}

/// Any module `new` makes, with stable ids and its initial values drawn from `seed` alone.
pub fn build_seeded<M: Module>(device: &Device, seed: u64, new: impl FnOnce() -> M) -> M {
    // A panic elsewhere while the lock was held leaves nothing half-done that matters here.
    let _guard = SEEDED_BUILD
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    device.seed(seed);
    // Mapping to stable ids takes every parameter's value, so the lazy initialisation runs
    // here, under the lock, and not at some later first use.
    with_stable_ids(new())
}

/// Why weights could not be read.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    #[error("weights are not valid safetensors: {0}")]
    Format(String),
    #[error("weights do not fit the network: {0}")]
    Mismatch(String),
    #[error("weights hold non-finite values: tensor {0}")]
    NonFinite(String),
}

/// Serialises weights with their version and the network configuration.
pub fn to_bytes(
    model: &ActorCritic,
    config: &NetConfig,
    version: u64,
) -> Result<Vec<u8>, WeightsError> {
    let config_json =
        serde_json::to_string(config).map_err(|e| WeightsError::Format(e.to_string()))?;
    let mut store = SafetensorsStore::from_bytes(None)
        .metadata(VERSION_KEY, version.to_string())
        .metadata(CONFIG_KEY, config_json);
    model
        .save_into(&mut store)
        .map_err(|e| WeightsError::Format(e.to_string()))?;
    let bytes = store
        .get_bytes()
        .map_err(|e| WeightsError::Format(e.to_string()))?;
    Ok(with_sorted_header(bytes))
}

/// The same file with its JSON header's keys sorted. Burn's writer keeps the metadata in a
/// hash map, so equal weights came out as files differing in the header's key order from run
/// to run; sorted, a seed fixes the bytes. The header keeps its length (it is the same JSON,
/// padded with spaces as before), so the data offsets stand.
fn with_sorted_header(mut bytes: Vec<u8>) -> Vec<u8> {
    use std::collections::BTreeMap;
    let Some(len) = bytes
        .get(..8)
        .and_then(|b| <[u8; 8]>::try_from(b).ok())
        .map(u64::from_le_bytes)
        .and_then(|n| usize::try_from(n).ok())
    else {
        return bytes;
    };
    let Some(header) = bytes.get(8..8usize.saturating_add(len)) else {
        return bytes;
    };
    // Every top-level value (the metadata and each tensor's entry) is an object: maps of
    // maps, read and written in key order.
    type Header = BTreeMap<String, BTreeMap<String, serde_json::Value>>;
    let Ok(sorted) = serde_json::from_slice::<Header>(header) else {
        return bytes;
    };
    match serde_json::to_vec(&sorted) {
        Ok(mut json) if json.len() <= len => {
            json.resize(len, b' ');
            bytes[8..8 + len].copy_from_slice(&json);
            bytes
        }
        _ => bytes,
    }
}

/// The version and configuration stored with weights, without loading them.
pub fn read_header(bytes: &[u8]) -> Result<(u64, NetConfig), WeightsError> {
    let (_, meta) = safetensors::SafeTensors::read_metadata(bytes)
        .map_err(|e| WeightsError::Format(e.to_string()))?;
    let meta = meta
        .metadata()
        .clone()
        .ok_or_else(|| WeightsError::Format("no metadata".into()))?;
    let version = meta
        .get(VERSION_KEY)
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| WeightsError::Format(format!("no {VERSION_KEY}")))?;
    let config = meta
        .get(CONFIG_KEY)
        .ok_or_else(|| WeightsError::Format(format!("no {CONFIG_KEY}")))
        .and_then(|c| serde_json::from_str(c).map_err(|e| WeightsError::Format(e.to_string())))?;
    Ok((version, config))
}

/// Checks that every floating-point tensor holds finite values only; names the first that
/// does not.
pub fn check_finite(bytes: &[u8]) -> Result<(), WeightsError> {
    use safetensors::Dtype;
    let st = safetensors::SafeTensors::deserialize(bytes)
        .map_err(|e| WeightsError::Format(e.to_string()))?;
    for (name, view) in st.iter() {
        let data = view.data();
        let finite = match view.dtype() {
            Dtype::F32 => data
                .chunks_exact(4)
                .all(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]).is_finite()),
            Dtype::F64 => data.chunks_exact(8).all(|c| {
                let mut b = [0u8; 8];
                b.copy_from_slice(c);
                f64::from_le_bytes(b).is_finite()
            }),
            // Half precision: exponent bits all ones is inf or NaN.
            Dtype::F16 => data
                .chunks_exact(2)
                .all(|c| u16::from_le_bytes([c[0], c[1]]) & 0x7c00 != 0x7c00),
            Dtype::BF16 => data
                .chunks_exact(2)
                .all(|c| u16::from_le_bytes([c[0], c[1]]) & 0x7f80 != 0x7f80),
            _ => true,
        };
        if !finite {
            return Err(WeightsError::NonFinite(proto::rejections::label(name)));
        }
    }
    Ok(())
}

/// Loads weights into `model` (all parameters must be present, shaped alike and finite, and no
/// other tensor in the file);
/// returns the version. On any error `model` is left as it was.
pub fn load(model: &mut ActorCritic, bytes: &[u8]) -> Result<u64, WeightsError> {
    let (version, _) = read_header(bytes)?;
    check_finite(bytes)?;
    // Into a copy (tensors are shared until written), so a failure halfway leaves no mix.
    let mut candidate = model.clone();
    let mut store = SafetensorsStore::from_bytes(Some(bytes.to_vec()));
    let result = candidate
        .load_from(&mut store)
        .map_err(|e| WeightsError::Mismatch(e.to_string()))?;
    if !result.missing.is_empty() {
        return Err(WeightsError::Mismatch(format!(
            "missing {:?}",
            result.missing
        )));
    }
    // A tensor the network has no place for means another network (e.g. one with the task
    // FiLM), whose behaviour these weights would not reproduce.
    if !result.unused.is_empty() {
        return Err(WeightsError::Mismatch(format!(
            "not in this network: {:?}",
            result.unused
        )));
    }
    *model = candidate;
    Ok(version)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::{Method, Sizes};
    use crate::layers::to_vec;
    use proto::{ActionSpace, ObsSpace, PredicateSpec};

    /// A tiny PlatoLTL network over a 3-D vector observation with these predicates.
    pub(crate) fn tiny(predicates: Vec<PredicateSpec>) -> NetConfig {
        NetConfig {
            max_props: 4,
            sizes: Sizes::tiny(),
            ..NetConfig::new(
                Method::Plato,
                ObsSpace::Vector { dim: 3 },
                ActionSpace::Continuous { dim: 3 },
                predicates,
            )
        }
    }

    #[test]
    fn round_trip_keeps_values_ids_and_version() {
        let device = crate::cpu_device();
        let config = tiny(vec![PredicateSpec::new("pos", 3)]);
        let a = build(&config, &device, 1);
        let bytes = to_bytes(&a, &config, 42).unwrap();
        let (v, c) = read_header(&bytes).unwrap();
        assert_eq!((v, &c), (42, &config));
        let mut b = build(&config, &device, 2);
        assert_eq!(a.head.weight.id, b.head.weight.id);
        assert_ne!(to_vec(a.head.weight.val()), to_vec(b.head.weight.val()));
        assert_eq!(load(&mut b, &bytes).unwrap(), 42);
        assert_eq!(to_vec(a.head.weight.val()), to_vec(b.head.weight.val()));
        assert_eq!(
            to_vec(a.sequence.gru.update_gate.input_transform.weight.val()),
            to_vec(b.sequence.gru.update_gate.input_transform.weight.val())
        );
        assert!(load(&mut b, b"not safetensors").is_err());
        let other = NetConfig {
            sizes: Sizes::default(),
            ..config
        };
        let mut c = build(&other, &device, 3);
        assert!(load(&mut c, &bytes).is_err());
    }

    /// Weights of a network with parameters more (the task FiLM of the first convolution) do
    /// not load into one without them, nor the other way round: neither would act as the
    /// network that was saved.
    #[test]
    fn weights_of_a_network_with_more_parameters_are_refused_both_ways() {
        let device = crate::cpu_device();
        let plain = NetConfig {
            max_props: 4,
            sizes: Sizes::tiny(),
            ..NetConfig::new(
                Method::Plato,
                ObsSpace::Grid {
                    channels: 2,
                    height: 9,
                    width: 9,
                },
                ActionSpace::Discrete { n: 5 },
                vec![PredicateSpec::new("loc", 2)],
            )
        };
        let film = NetConfig {
            grid_task_film: true,
            ..plain.clone()
        };
        let from_film = to_bytes(&build(&film, &device, 1), &film, 3).unwrap();
        let from_plain = to_bytes(&build(&plain, &device, 1), &plain, 3).unwrap();
        let mut p = build(&plain, &device, 2);
        let before = to_vec(p.head.weight.val());
        match load(&mut p, &from_film) {
            Err(WeightsError::Mismatch(m)) => assert!(m.contains("not in this network"), "{m}"),
            other => panic!("FiLM weights into a network without it: {other:?}"),
        }
        assert_eq!(to_vec(p.head.weight.val()), before);
        let mut f = build(&film, &device, 2);
        match load(&mut f, &from_plain) {
            Err(WeightsError::Mismatch(m)) => assert!(m.contains("missing"), "{m}"),
            other => panic!("weights without the FiLM into a network with it: {other:?}"),
        }
        assert_eq!(load(&mut f, &from_film).unwrap(), 3);
        assert_eq!(load(&mut p, &from_plain).unwrap(), 3);
    }

    #[test]
    fn non_finite_or_misfit_weights_leave_the_network_as_it_was() {
        let device = crate::cpu_device();
        let config = tiny(vec![PredicateSpec::on("pos", 3, -1.0, 1.0)]);
        let a = build(&config, &device, 1);
        let mut nan = to_bytes(&a, &config, 5).unwrap();
        assert!(check_finite(&nan).is_ok());
        // The data region ends the file; every parameter is f32.
        let end = nan.len();
        nan[end - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
        let mut b = build(&config, &device, 2);
        let before = to_vec(b.head.weight.val());
        assert!(matches!(
            load(&mut b, &nan),
            Err(WeightsError::NonFinite(_))
        ));
        assert_eq!(to_vec(b.head.weight.val()), before);
        // Networks are checked against the environment before they are built.
        let (_, net) = read_header(&nan).unwrap();
        let preds = [PredicateSpec::on("pos", 3, -1.0, 1.0)];
        let cont = ActionSpace::Continuous { dim: 3 };
        assert!(net.check_fits(config.obs, cont, &preds).is_ok());
        assert!(
            net.check_fits(ObsSpace::Vector { dim: 4 }, cont, &preds)
                .is_err()
        );
        let grid = ActionSpace::Discrete { n: 5 };
        assert!(net.check_fits(config.obs, grid, &preds).is_err());
        assert!(
            net.check_fits(config.obs, cont, &[PredicateSpec::new("loc", 2)])
                .is_err()
        );
        let mut huge = net.clone();
        huge.sizes.obs_mlp = vec![1 << 20; 2];
        assert!(huge.check_fits(config.obs, cont, &preds).is_err());
        huge.sizes = Sizes::tiny();
        huge.max_true = 40;
        assert!(huge.check_fits(config.obs, cont, &preds).is_err());
    }
}
