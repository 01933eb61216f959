//! From an environment name and a method to the network configuration: spaces, predicates,
//! the token vocabulary (the training propositions) and the naive baselines' parameter slots.

use actor::propsets::{checkerboard, rgb_grid, train_rads};
use actor::{AnyEnv, Env, EnvKind};
use policy::{Method, NetConfig, Sizes};
use proto::Proposition;

/// The training propositions of an environment, the vocabulary of token-based methods.
/// XYZEnv and XYXYEnv train on continuous parameters, so they have none. RGBZoneEnv's is
/// the 11³ grid, or the `rgb_grid` side's of the number-of-propositions ablation.
pub fn training_vocabulary(env: EnvKind, rgb_grid_side: Option<usize>) -> Vec<Proposition> {
    match env {
        EnvKind::RgbZone => rgb_grid(rgb_grid_side.unwrap_or(11))
            .into_iter()
            .map(|c| Proposition::instance("at", c.to_vec()))
            .collect(),
        EnvKind::Fallout => checkerboard(0)
            .into_iter()
            .map(|[x, y]| Proposition::instance("loc", vec![f64::from(x), f64::from(y)]))
            .chain(
                train_rads()
                    .into_iter()
                    .map(|t| Proposition::instance("rad", vec![t])),
            )
            .collect(),
        EnvKind::Xyz | EnvKind::Xyxy => Vec::new(),
    }
}

/// Most distinct propositions in one of the environment's evaluation templates.
pub fn max_template_props(env: EnvKind) -> usize {
    proto::specs::paper_specs()
        .iter()
        .filter(|s| s.env == env.name())
        .filter_map(|s| proto::parse_ltl(&s.formula).ok())
        .map(|f| f.propositions().len())
        .max()
        .unwrap_or(1)
}

/// Most propositions true at once (DeepLTL's assignments): one zone colour; goal regions in
/// XYZEnv may overlap where a template conjoins them; two points in XYXYEnv; a cell and a
/// radiation threshold in FalloutWorld.
pub fn max_true(env: EnvKind) -> usize {
    match env {
        EnvKind::RgbZone => 1,
        _ => 2,
    }
}

/// The layer sizes of the paper's networks for `env` (`false`: the small smoke-run networks).
pub fn base_sizes(env: EnvKind, paper_networks: bool) -> Sizes {
    let mut sizes = if paper_networks {
        Sizes::default()
    } else {
        Sizes::small()
    };
    if paper_networks && env == EnvKind::RgbZone {
        sizes.film_hidden = 512;
    }
    sizes
}

/// The network configuration for `method` on `env` with the paper's sizes or the small ones.
pub fn net_config(env: EnvKind, method: Method, paper_networks: bool) -> NetConfig {
    net_config_sized(env, method, base_sizes(env, paper_networks))
}

/// The network configuration for `method` on `env` with the given layer sizes.
pub fn net_config_sized(env: EnvKind, method: Method, sizes: Sizes) -> NetConfig {
    let probe = AnyEnv::by_kind(env);
    NetConfig {
        vocab: if method.uses_position_tokens() || method == Method::Plato {
            Vec::new()
        } else {
            training_vocabulary(env, None)
        },
        max_props: max_template_props(env),
        max_true: max_true(env),
        sizes,
        ..NetConfig::new(
            method,
            probe.obs_shape(),
            probe.action_space(),
            env.predicate_specs(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vocabularies_and_slots_follow_the_paper() {
        assert_eq!(training_vocabulary(EnvKind::RgbZone, None).len(), 1331);
        // 221 checkerboard cells and 7 thresholds: 228 training propositions.
        assert_eq!(training_vocabulary(EnvKind::Fallout, None).len(), 228);
        assert_eq!(max_template_props(EnvKind::Xyz), 9);
        let c = net_config(EnvKind::Fallout, Method::Deepltl, true);
        assert_eq!(c.num_tokens(), 229);
        assert_eq!(c.param_width(), 2);
    }

    #[test]
    fn parameters_are_seen_on_minus_one_to_one() {
        for env in EnvKind::ALL {
            let c = net_config(env, Method::Plato, false);
            for p in &c.predicates {
                assert_eq!(p.ranges.len(), p.arity, "{env}: {} has a domain", p.name);
            }
            // The discrete training sets fill their domains: every parameter lands in
            // [−1, 1] and both ends are reached.
            let vocab = training_vocabulary(env, None);
            for spec in &c.predicates {
                let seen: Vec<f64> = vocab
                    .iter()
                    .filter(|p| p.name == spec.name)
                    .flat_map(|p| {
                        p.params
                            .iter()
                            .enumerate()
                            .map(|(i, &v)| spec.normalise(i, v))
                    })
                    .collect();
                if seen.is_empty() {
                    continue;
                }
                assert!(seen.iter().all(|v| (-1.0..=1.0).contains(v)), "{env}");
                if spec.name != "rad" {
                    // Thresholds are 0.2–0.8 of [0, 1]; colours and cells span theirs.
                    assert!(seen.contains(&-1.0) && seen.contains(&1.0));
                }
            }
        }
        let fallout = net_config(EnvKind::Fallout, Method::Plato, true);
        let loc = &fallout.predicates[0];
        assert_eq!((loc.normalise(0, 0.0), loc.normalise(1, 20.0)), (-1.0, 1.0));
        assert_eq!(fallout.predicates[1].normalise(0, 0.5), 0.0);
    }
}
