//! Prints LTL trees the way Spot and its tools write them, with every spelling varied: unary
//! operators glued to their operands (`GFa`, `X!a`, `F(a U b)`), binary temporal operators
//! glued to operands where Spot's lexer allows it (`a Ub`, `(a)Rb`), `V` for release, the
//! ASCII, Spin, Wring and Unicode spellings of each operator, and constants as `1`, `0`,
//! `true`, `TRUE`, `False`…. Parsing the output must give back the tree exactly.
//!
//! Shared by `proto/tests/spot_syntax.rs` and `automaton-service/tests/semantics.rs`.
#![allow(dead_code)]

use proto::Ltl;

/// A deterministic source of choices (splitmix64), seeded by the property test.
pub struct Choices(u64);

impl Choices {
    pub fn new(seed: u64) -> Self {
        Choices(seed)
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn pick<'a>(&mut self, options: &[&'a str]) -> &'a str {
        options[(self.next() % options.len() as u64) as usize]
    }

    fn coin(&mut self) -> bool {
        self.next() & 1 == 1
    }

    fn space(&mut self) -> &'static str {
        if self.coin() { " " } else { "" }
    }
}

/// `f` in Spot's compact style, spellings chosen by `c`.
pub fn print(f: &Ltl, c: &mut Choices) -> String {
    let mut out = String::new();
    write(f, c, &mut out);
    out
}

// The printer's binding levels, as in `proto::ltl` (255: never needs parentheses).
fn prec(f: &Ltl) -> u8 {
    match f {
        Ltl::Implies(..) | Ltl::Equiv(..) => 1,
        Ltl::Or(_) => 2,
        Ltl::Xor(..) => 3,
        Ltl::And(_) => 4,
        Ltl::Until(..) | Ltl::Release(..) | Ltl::WeakUntil(..) | Ltl::StrongRelease(..) => 6,
        _ => u8::MAX,
    }
}

/// Writes `f`; returns whether the text ends an operand in Spot's sense (an atom, a quoted
/// name or `)`), after which `U`, `R`, `V`, `W`, `M` may be glued to what follows.
fn write(f: &Ltl, c: &mut Choices, out: &mut String) -> bool {
    match f {
        Ltl::True => {
            out.push_str(c.pick(&["true", "1", "TRUE", "True", "tRuE"]));
            false
        }
        Ltl::False => {
            out.push_str(c.pick(&["false", "0", "FALSE", "False", "fAlSe"]));
            false
        }
        Ltl::Atom(p) => {
            out.push_str(&p.to_string());
            true
        }
        Ltl::Not(a) => unary(c.pick(&["!", "~", "¬"]), a, c, out),
        Ltl::Next(a) => unary(c.pick(&["X", "()", "○", "X[1]", "X[!]", "Ⓧ"]), a, c, out),
        Ltl::Finally(a) => unary(c.pick(&["F", "<>", "◇", "F[0..]", "F[0:$]"]), a, c, out),
        Ltl::Globally(a) => unary(
            c.pick(&["G", "[]", "□", "G[0..]", "G[0 to inf]"]),
            a,
            c,
            out,
        ),
        Ltl::And(xs) => nary(f, xs, c.pick(&["&", "&&", "/\\", "∧", "*"]), c, out),
        Ltl::Or(xs) => nary(f, xs, c.pick(&["|", "||", "\\/", "∨", "+"]), c, out),
        Ltl::Xor(a, b) => binary(f, a, c.pick(&["xor", "^", "⊕"]), b, false, c, out),
        Ltl::Implies(a, b) => binary(f, a, c.pick(&["->", "=>", "-->", "→"]), b, true, c, out),
        Ltl::Equiv(a, b) => binary(f, a, c.pick(&["<->", "<=>", "<-->", "↔"]), b, true, c, out),
        Ltl::Until(a, b) => binary(f, a, "U", b, true, c, out),
        Ltl::Release(a, b) => binary(f, a, c.pick(&["R", "V"]), b, true, c, out),
        Ltl::WeakUntil(a, b) => binary(f, a, "W", b, true, c, out),
        Ltl::StrongRelease(a, b) => binary(f, a, "M", b, true, c, out),
    }
}

fn operand(x: &Ltl, parens: bool, c: &mut Choices, out: &mut String) -> bool {
    if parens {
        out.push('(');
        out.push_str(c.space());
        write(x, c, out);
        out.push_str(c.space());
        out.push(')');
        true
    } else {
        write(x, c, out)
    }
}

fn unary(op: &str, a: &Ltl, c: &mut Choices, out: &mut String) -> bool {
    out.push_str(op);
    let parens = prec(a) != u8::MAX;
    // Glued, unless gluing would make another word: `F` + `1` is the atom `F1`, `F` + `alse…`
    // is the constant `False`.
    let mut body = String::new();
    let ends = operand(a, parens, c, &mut body);
    let letter = op.ends_with(|ch: char| ch.is_ascii_alphabetic());
    let joins = body.starts_with(|ch: char| ch.is_ascii_digit())
        || (op.ends_with('F')
            && body
                .get(..4)
                .is_some_and(|s| s.eq_ignore_ascii_case("alse")));
    if (letter && joins) || c.coin() {
        out.push(' ');
    }
    out.push_str(&body);
    ends
}

fn nary(f: &Ltl, xs: &[Ltl], op: &str, c: &mut Choices, out: &mut String) -> bool {
    let me = prec(f);
    let mut ends = false;
    for (i, x) in xs.iter().enumerate() {
        if i > 0 {
            out.push_str(c.space());
            out.push_str(op);
            out.push_str(c.space());
        }
        ends = operand(x, prec(x) <= me, c, out);
    }
    ends
}

fn binary(
    f: &Ltl,
    a: &Ltl,
    op: &str,
    b: &Ltl,
    right_assoc: bool,
    c: &mut Choices,
    out: &mut String,
) -> bool {
    let me = prec(f);
    let pa = prec(a) < me || (right_assoc && prec(a) == me);
    let pb = prec(b) < me || (!right_assoc && prec(b) == me);
    let left_ends_operand = operand(a, pa, c, out);
    let word_op = op.chars().all(|ch| ch.is_ascii_alphabetic());
    if word_op {
        // A letter after a bare atom would extend it (`aU`); after `)` or `"` it may be glued.
        let after_word =
            out.ends_with(|ch: char| ch.is_ascii_alphanumeric() || ch == '_' || ch == '.');
        let glue_left = !after_word && left_ends_operand && c.coin();
        if !glue_left {
            out.push(' ');
        }
        out.push_str(op);
        // Glued to the right only where Spot's lexer is after an operand; `xor` never (it
        // would be read as one word with what follows).
        let glue_right = op.len() == 1 && left_ends_operand && c.coin();
        if !glue_right {
            out.push(' ');
        }
    } else {
        out.push_str(c.space());
        out.push_str(op);
        out.push_str(c.space());
    }
    operand(b, pb, c, out)
}
