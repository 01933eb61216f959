//! A seed fixes a network's initial weights even while other threads build networks of their
//! own: burn's random source is one per process, so an unguarded seed-then-draw in one thread
//! interleaves with another's draws (as parallel test threads' did). And equal weights make
//! equal files.

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;
use policy::config::{Method, NetConfig, Sizes};
use policy::weights;
use proto::{ActionSpace, ObsSpace, PredicateSpec, Proposition};

fn config() -> NetConfig {
    NetConfig {
        vocab: (0..4)
            .map(|i| Proposition::instance("pos", vec![0.1 * i as f64, -0.2, 0.3]))
            .collect(),
        max_props: 4,
        sizes: Sizes::tiny(),
        ..NetConfig::new(
            Method::Plato,
            ObsSpace::Vector { dim: 5 },
            ActionSpace::Continuous { dim: 2 },
            vec![PredicateSpec::new("pos", 3)],
        )
    }
}

/// Every parameter's values, in module order.
struct Values(Vec<f32>);

impl ModuleVisitor for Values {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let data = param.val().into_data().convert::<f32>();
        self.0.extend(data.iter::<f32>());
    }
}

fn initial_weights(net: &NetConfig, seed: u64) -> Vec<f32> {
    let model = weights::build(net, &policy::cpu_device(), seed);
    let mut values = Values(Vec::new());
    model.visit(&mut values);
    values.0
}

#[test]
fn a_seed_fixes_the_weights_whatever_other_threads_build() {
    let net = config();
    let seeds = [1u64, 2, 3];
    let reference: Vec<Vec<f32>> = seeds.iter().map(|&s| initial_weights(&net, s)).collect();
    assert_ne!(
        reference[0], reference[1],
        "different seeds, different weights"
    );
    assert!(
        initial_weights(&net, 1) == reference[0],
        "sequential rebuild"
    );
    std::thread::scope(|scope| {
        for t in 0..6usize {
            let (net, reference) = (&net, &reference);
            scope.spawn(move || {
                for round in 0..20 {
                    let i = (t + round) % seeds.len();
                    assert!(
                        initial_weights(net, seeds[i]) == reference[i],
                        "thread {t}, round {round}: seed {} built other weights",
                        seeds[i]
                    );
                }
            });
        }
    });
}

#[test]
fn equal_weights_make_equal_files_that_load_back() {
    let net = config();
    let device = policy::cpu_device();
    let files: Vec<Vec<u8>> = (0..4)
        .map(|_| weights::to_bytes(&weights::build(&net, &device, 9), &net, 7).expect("weights"))
        .collect();
    assert!(files.iter().all(|f| f == &files[0]), "one seed, one file");
    let (version, read) = weights::read_header(&files[0]).expect("header");
    assert_eq!((version, &read), (7, &net));
    let mut other = weights::build(&net, &device, 10);
    assert_eq!(weights::load(&mut other, &files[0]).expect("loads"), 7);
    let mut values = Values(Vec::new());
    other.visit(&mut values);
    assert!(
        values.0 == initial_weights(&net, 9),
        "the file holds the weights"
    );
}
