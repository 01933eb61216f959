//! Alphabet constraints: which assignments an environment can produce.
//!
//! An environment rarely produces every subset of the propositions: an agent is in at most one
//! zone, a point is at most at one position, radiation above 0.5 is also above 0.3. Stating
//! this lets the translation drop impossible transitions and states, and lets formula
//! minimisation treat impossible assignments as don't-cares.

pub use proto::Constraint;
use proto::{BoolFormula, Proposition};

use crate::bdd::{Bdd, FALSE, Node, TRUE};

/// Compiles constraints to the BDD of allowed assignments over `atoms`. Propositions that do
/// not occur in the formula are existentially projected away: they cannot restrict it.
pub fn care_set(
    bdd: &mut Bdd,
    atoms: &[Proposition],
    constraints: &[Constraint],
) -> Result<Node, String> {
    let index = |p: &Proposition| atoms.iter().position(|a| a == p).map(|i| i as u32);
    let mut care = TRUE;
    for c in constraints {
        let node = match c {
            Constraint::Exclusive(props) | Constraint::AtMost(_, props) => {
                let vars: Vec<u32> = if props.is_empty() {
                    (0..atoms.len() as u32).collect()
                } else {
                    props.iter().filter_map(index).collect()
                };
                let k = match c {
                    Constraint::AtMost(k, _) => *k,
                    _ => 1,
                };
                at_most(bdd, &vars, k)
            }
            Constraint::Implies(a, b) => match (index(a), index(b)) {
                (Some(a), Some(b)) => {
                    let na = bdd.lit(a, false);
                    let vb = bdd.var(b);
                    bdd.or(na, vb)
                }
                _ => TRUE,
            },
            Constraint::Formula(f) => {
                if f.is_epsilon() || contains_epsilon(f) {
                    return Err(format!("constraint '{f}' mentions EPSILON"));
                }
                let extra = atoms.len() as u32;
                let mut others: Vec<Proposition> = Vec::new();
                let n = bool_to_bdd(bdd, f, &mut |p| {
                    index(p).unwrap_or_else(|| {
                        let i = others.iter().position(|o| o == p).unwrap_or_else(|| {
                            others.push(p.clone());
                            others.len() - 1
                        });
                        extra + i as u32
                    })
                });
                bdd.exists(n, &|v| v >= extra)
            }
        };
        care = bdd.and(care, node);
    }
    if care == FALSE {
        return Err("the alphabet constraints allow no assignment at all".to_string());
    }
    Ok(care)
}

fn contains_epsilon(f: &BoolFormula) -> bool {
    match f {
        BoolFormula::Epsilon => true,
        BoolFormula::Not(g) => contains_epsilon(g),
        BoolFormula::And(xs) | BoolFormula::Or(xs) => xs.iter().any(contains_epsilon),
        _ => false,
    }
}

/// The BDD of a Boolean formula, with propositions numbered by `var`.
pub fn bool_to_bdd(
    bdd: &mut Bdd,
    f: &BoolFormula,
    var: &mut impl FnMut(&Proposition) -> u32,
) -> Node {
    match f {
        BoolFormula::True => TRUE,
        BoolFormula::False | BoolFormula::Epsilon => FALSE,
        BoolFormula::Prop(p) => {
            let v = var(p);
            bdd.var(v)
        }
        BoolFormula::Not(g) => {
            let n = bool_to_bdd(bdd, g, var);
            bdd.not(n)
        }
        BoolFormula::And(xs) => {
            let mut acc = TRUE;
            for x in xs {
                let n = bool_to_bdd(bdd, x, var);
                acc = bdd.and(acc, n);
            }
            acc
        }
        BoolFormula::Or(xs) => {
            let mut acc = FALSE;
            for x in xs {
                let n = bool_to_bdd(bdd, x, var);
                acc = bdd.or(acc, n);
            }
            acc
        }
    }
}

/// At most `k` of `vars` are true.
pub fn at_most(bdd: &mut Bdd, vars: &[u32], k: usize) -> Node {
    let mut sorted = vars.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    // `k` comes from requests and may be any usize: when it allows every variable the
    // constraint says nothing, and otherwise it is below the variable count, so it never
    // sizes an allocation and `k + 1` cannot wrap.
    if k >= sorted.len() {
        return TRUE;
    }
    // le[j]: at most j of the variables processed so far (a suffix of `sorted`) are true.
    let mut le: Vec<Node> = vec![TRUE; k + 1];
    for &v in sorted.iter().rev() {
        let pv = bdd.var(v);
        let nv = bdd.lit(v, false);
        let mut next = Vec::with_capacity(k + 1);
        for j in 0..=k {
            // at most j with v: v true and at most j-1 in the rest, or v false and at most j.
            let with_v = if j == 0 {
                FALSE
            } else {
                bdd.and(pv, le[j - 1])
            };
            let without = bdd.and(nv, le[j]);
            next.push(bdd.or(with_v, without));
        }
        le = next;
    }
    le[k]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constraints_compile() {
        let atoms: Vec<Proposition> = ["a", "b", "c"]
            .iter()
            .map(|s| Proposition::atom(*s))
            .collect();
        let mut bdd = Bdd::new();
        let care = care_set(&mut bdd, &atoms, &[Constraint::Exclusive(vec![])]).unwrap();
        assert_eq!(bdd.sat_count(care, 3), 4.0);
        let care = care_set(&mut bdd, &atoms, &[Constraint::AtMost(2, vec![])]).unwrap();
        assert_eq!(bdd.sat_count(care, 3), 7.0);
        let care = care_set(
            &mut bdd,
            &atoms,
            &[Constraint::Implies(
                Proposition::atom("a"),
                Proposition::atom("b"),
            )],
        )
        .unwrap();
        assert_eq!(bdd.sat_count(care, 3), 6.0);
        // A constraint on a proposition outside the formula does not restrict it.
        let f = BoolFormula::parse("a -> z").unwrap();
        let care = care_set(&mut bdd, &atoms, &[Constraint::Formula(f)]).unwrap();
        assert_eq!(care, TRUE);
        let f = BoolFormula::parse("a & !a").unwrap();
        assert!(care_set(&mut bdd, &atoms, &[Constraint::Formula(f)]).is_err());
    }

    #[test]
    fn at_most_with_any_k() {
        let mut bdd = Bdd::new();
        let vars = [0, 1, 2, 2];
        // k at or above the number of distinct variables allows everything, however large.
        for k in [3, 4, 1_000_000_000_000, usize::MAX] {
            assert_eq!(at_most(&mut bdd, &vars, k), TRUE, "k = {k}");
        }
        let expected = [(0, 1.0), (1, 4.0), (2, 7.0)];
        for (k, count) in expected {
            let n = at_most(&mut bdd, &vars, k);
            assert_eq!(bdd.sat_count(n, 3), count, "k = {k}");
        }
        assert_eq!(at_most(&mut bdd, &[], 0), TRUE);
    }
}
