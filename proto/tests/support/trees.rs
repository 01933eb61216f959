//! Random LTL syntax trees over given leaves, with every operator and n-ary `&`/`|`; shared by
//! the parser's property tests.
#![allow(dead_code)]

use proptest::prelude::*;
use proto::Ltl;

/// Trees of depth at most `depth` (about `size` nodes) over `leaf`.
pub fn trees(leaf: BoxedStrategy<Ltl>, depth: u32, size: u32) -> impl Strategy<Value = Ltl> {
    leaf.prop_recursive(depth, size, 3, |inner| {
        let b = |x: Ltl| Box::new(x);
        prop_oneof![
            inner.clone().prop_map(move |x| Ltl::Not(b(x))),
            inner.clone().prop_map(move |x| Ltl::Next(b(x))),
            inner.clone().prop_map(move |x| Ltl::Finally(b(x))),
            inner.clone().prop_map(move |x| Ltl::Globally(b(x))),
            proptest::collection::vec(inner.clone(), 2..4).prop_map(Ltl::And),
            proptest::collection::vec(inner.clone(), 2..4).prop_map(Ltl::Or),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Implies(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Equiv(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Xor(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Until(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Release(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::WeakUntil(b(x), b(y))),
            (inner.clone(), inner).prop_map(move |(x, y)| Ltl::StrongRelease(b(x), b(y))),
        ]
    })
}
