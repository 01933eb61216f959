//! LTL formulae in Spot's syntax: the abstract syntax tree, a parser and a printer.
//!
//! Grammar, from the loosest to the tightest binding (as in Spot's `parsetl.yy`; the lexical
//! rules, such as `GFa` being `G F a`, are in `lexer`):
//!
//! | operators | associativity |
//! |---|---|
//! | `->` `=>` `-->` `→`, `<->` `<=>` `<-->` `↔` | right |
//! | `\|` `\|\|` `\/` `+` `∨` | left |
//! | `xor` `^` `⊕` | left |
//! | `&` `&&` `/\` `∧` | left |
//! | `*` (Wring's conjunction) | left |
//! | `U`, `R` `V`, `W`, `M` | right |
//! | prefix `F` `<>` `F[n..m]`, `G` `[]` `G[n..m]` | — |
//! | prefix `X` `()` `X[n]` `X[!]` | — |
//! | prefix `!` `~` `¬` | — |
//!
//! Constants are `true` and `false` in any letter case, `1` and `0`. Atoms are identifiers,
//! "quoted names", or predicate instances `name(p1, …, pn)` with numeric parameters (PlatoLTL's
//! extension), optionally followed by Wring's `=0` (negated) or `=1`. Bounded operators are
//! expanded as Spot expands them: `X[2] a = X X a`, `F[1..3] a = X(a | X(a | X a))`,
//! `G[2..] a = X X G a`. Strong next (`X[!]`, `Ⓧ`) is `X`: the two agree on infinite words.
//! PSL/SERE syntax is rejected with a message that says so. `deploy/AUTOMATON_API.md` lists
//! every form with its behaviour.
//!
//! Parsing never panics and never overflows the stack: input size, node count and nesting depth
//! are bounded, and every error names its position with a caret.

use std::fmt;

use crate::lexer::{Bracket, Tok, Token, lex};
use crate::proposition::Proposition;

/// Longest accepted input, in bytes.
pub const MAX_INPUT_BYTES: usize = 1 << 20;
/// Most syntax-tree nodes in one formula.
pub const MAX_NODES: usize = 100_000;
/// Deepest accepted nesting of operators.
pub const MAX_DEPTH: usize = 256;

/// An LTL formula as written. Conjunctions and disjunctions are n-ary.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Ltl {
    True,
    False,
    Atom(Proposition),
    Not(Box<Ltl>),
    And(Vec<Ltl>),
    Or(Vec<Ltl>),
    Xor(Box<Ltl>, Box<Ltl>),
    Implies(Box<Ltl>, Box<Ltl>),
    Equiv(Box<Ltl>, Box<Ltl>),
    /// `X φ`
    Next(Box<Ltl>),
    /// `F φ`
    Finally(Box<Ltl>),
    /// `G φ`
    Globally(Box<Ltl>),
    /// `φ U ψ`
    Until(Box<Ltl>, Box<Ltl>),
    /// `φ R ψ`
    Release(Box<Ltl>, Box<Ltl>),
    /// `φ W ψ`
    WeakUntil(Box<Ltl>, Box<Ltl>),
    /// `φ M ψ`
    StrongRelease(Box<Ltl>, Box<Ltl>),
}

impl Ltl {
    pub fn atom(name: &str) -> Ltl {
        Ltl::Atom(Proposition::atom(name))
    }

    /// The distinct propositions of the formula, in order of first occurrence.
    pub fn propositions(&self) -> Vec<Proposition> {
        let mut out: Vec<Proposition> = Vec::new();
        self.visit(&mut |f| {
            if let Ltl::Atom(p) = f
                && !out.contains(p)
            {
                out.push(p.clone());
            }
        });
        out
    }

    /// Number of syntax-tree nodes.
    pub fn size(&self) -> usize {
        let mut n = 0;
        self.visit(&mut |_| n += 1);
        n
    }

    /// Calls `f` on every node, parents before children, left to right.
    pub fn visit(&self, f: &mut impl FnMut(&Ltl)) {
        f(self);
        for c in self.children() {
            c.visit(f);
        }
    }

    /// The direct subformulae.
    pub fn children(&self) -> Vec<&Ltl> {
        match self {
            Ltl::True | Ltl::False | Ltl::Atom(_) => vec![],
            Ltl::Not(a) | Ltl::Next(a) | Ltl::Finally(a) | Ltl::Globally(a) => vec![a],
            Ltl::And(xs) | Ltl::Or(xs) => xs.iter().collect(),
            Ltl::Xor(a, b)
            | Ltl::Implies(a, b)
            | Ltl::Equiv(a, b)
            | Ltl::Until(a, b)
            | Ltl::Release(a, b)
            | Ltl::WeakUntil(a, b)
            | Ltl::StrongRelease(a, b) => vec![a, b],
        }
    }

    /// Replaces every atom by `f(atom)`, e.g. to bind placeholders to predicate instances.
    pub fn map_atoms(&self, f: &mut impl FnMut(&Proposition) -> Ltl) -> Ltl {
        self.map_atoms_dyn(f)
    }

    // A trait object keeps the recursion at one instantiation.
    fn map_atoms_dyn(&self, f: &mut dyn FnMut(&Proposition) -> Ltl) -> Ltl {
        let mut b = |x: &Ltl| Box::new(x.map_atoms_dyn(f));
        match self {
            Ltl::True => Ltl::True,
            Ltl::False => Ltl::False,
            Ltl::Atom(p) => f(p),
            Ltl::Not(a) => Ltl::Not(b(a)),
            Ltl::Next(a) => Ltl::Next(b(a)),
            Ltl::Finally(a) => Ltl::Finally(b(a)),
            Ltl::Globally(a) => Ltl::Globally(b(a)),
            Ltl::And(xs) => Ltl::And(xs.iter().map(|x| *b(x)).collect()),
            Ltl::Or(xs) => Ltl::Or(xs.iter().map(|x| *b(x)).collect()),
            Ltl::Xor(x, y) => Ltl::Xor(b(x), b(y)),
            Ltl::Implies(x, y) => Ltl::Implies(b(x), b(y)),
            Ltl::Equiv(x, y) => Ltl::Equiv(b(x), b(y)),
            Ltl::Until(x, y) => Ltl::Until(b(x), b(y)),
            Ltl::Release(x, y) => Ltl::Release(b(x), b(y)),
            Ltl::WeakUntil(x, y) => Ltl::WeakUntil(b(x), b(y)),
            Ltl::StrongRelease(x, y) => Ltl::StrongRelease(b(x), b(y)),
        }
    }

    /// Whether the formula has no temporal operator.
    pub fn is_propositional(&self) -> bool {
        let mut temporal = false;
        self.visit(&mut |f| {
            temporal |= matches!(
                f,
                Ltl::Next(_)
                    | Ltl::Finally(_)
                    | Ltl::Globally(_)
                    | Ltl::Until(..)
                    | Ltl::Release(..)
                    | Ltl::WeakUntil(..)
                    | Ltl::StrongRelease(..)
            )
        });
        !temporal
    }
}

impl std::str::FromStr for Ltl {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_ltl(s)
    }
}

// ---------------------------------------------------------------------------------------------
// Errors

/// A syntax error: what was expected, what was found, and where.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct ParseError {
    /// The text that was parsed.
    pub input: String,
    /// Byte offset of the offending token.
    pub offset: usize,
    /// What went wrong, e.g. "expected ')' but found 'U'".
    pub message: String,
}

impl ParseError {
    pub(crate) fn new(input: &str, offset: usize, message: impl Into<String>) -> Self {
        ParseError {
            input: input.to_string(),
            offset: offset.min(input.len()),
            message: message.into(),
        }
    }

    /// 1-based column (in characters) of the error.
    pub fn column(&self) -> usize {
        let prefix = self.input.get(..self.offset).unwrap_or(&self.input);
        prefix.chars().count() + 1
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "syntax error at column {}: {}",
            self.column(),
            self.message
        )?;
        // Show at most one line around the error, so huge inputs stay readable.
        let line_start = self.input[..self.offset].rfind('\n').map_or(0, |i| i + 1);
        let line_end = self.input[self.offset..]
            .find('\n')
            .map_or(self.input.len(), |i| self.offset + i);
        let line = &self.input[line_start..line_end];
        let col = self.input[line_start..self.offset].chars().count();
        let (shown, caret) = if line.chars().count() > 120 {
            let from = col.saturating_sub(60);
            let s: String = line.chars().skip(from).take(120).collect();
            (format!("…{s}…"), col - from + 1)
        } else {
            (line.to_string(), col)
        };
        writeln!(f, "  {shown}")?;
        write!(f, "  {}^", " ".repeat(caret))
    }
}

// ---------------------------------------------------------------------------------------------
// Parser

/// Parses an LTL formula in Spot's syntax.
pub fn parse_ltl(input: &str) -> Result<Ltl, ParseError> {
    let toks = lex(input)?;
    let mut p = Parser::new(input, &toks);
    let f = p.expr(0, 0)?;
    p.expect_eof()?;
    Ok(f.node)
}

/// A parsed subformula with bookkeeping for limits and n-ary flattening.
pub(crate) struct Parsed<T> {
    pub node: T,
    pub depth: usize,
    /// Set on conjunctions/disjunctions built by the current operator chain, cleared by
    /// parentheses, so that `(a & b) & c` keeps its shape.
    open_chain: bool,
}

impl<T> Parsed<T> {
    pub(crate) fn new(node: T, depth: usize) -> Self {
        Parsed {
            node,
            depth,
            open_chain: false,
        }
    }
}

#[derive(Clone, Copy)]
enum Infix {
    Implies,
    Equiv,
    Or,
    Xor,
    And,
    Star,
    Until,
    Release,
    WeakUntil,
    StrongRelease,
}

// Spot's precedences (`parsetl.yy`), loosest first.
const BP_IMPLIES: u8 = 1;
const BP_OR: u8 = 2;
const BP_XOR: u8 = 3;
const BP_AND: u8 = 4;
const BP_STAR: u8 = 5;
const BP_TEMPORAL: u8 = 6;
const BP_FG: u8 = 7;
const BP_X: u8 = 8;
const BP_NOT: u8 = 9;

fn infix(tok: &Tok) -> Option<(Infix, u8, u8)> {
    // (operator, left binding power, right binding power); right < left+1 means right-assoc.
    Some(match tok {
        Tok::Implies => (Infix::Implies, BP_IMPLIES, BP_IMPLIES),
        Tok::Equiv => (Infix::Equiv, BP_IMPLIES, BP_IMPLIES),
        Tok::Or => (Infix::Or, BP_OR, BP_OR + 1),
        Tok::Xor => (Infix::Xor, BP_XOR, BP_XOR + 1),
        Tok::And => (Infix::And, BP_AND, BP_AND + 1),
        Tok::Star => (Infix::Star, BP_STAR, BP_STAR + 1),
        Tok::Until => (Infix::Until, BP_TEMPORAL, BP_TEMPORAL),
        Tok::Release => (Infix::Release, BP_TEMPORAL, BP_TEMPORAL),
        Tok::WeakUntil => (Infix::WeakUntil, BP_TEMPORAL, BP_TEMPORAL),
        Tok::StrongRelease => (Infix::StrongRelease, BP_TEMPORAL, BP_TEMPORAL),
        _ => return None,
    })
}

/// Which bounded operator a [`Bracket`] follows.
#[derive(Clone, Copy, PartialEq)]
enum Bounded {
    Next,
    Finally,
    Globally,
}

/// A checked bound: `min` steps first, then `max - min` more (`None`: unbounded).
struct Bound {
    min: usize,
    max: Option<usize>,
}

pub(crate) struct Parser<'a> {
    pub input: &'a str,
    pub toks: &'a [Token],
    pub pos: usize,
    pub nodes: usize,
}

impl<'a> Parser<'a> {
    pub fn new(input: &'a str, toks: &'a [Token]) -> Self {
        Parser {
            input,
            toks,
            pos: 0,
            nodes: 0,
        }
    }

    fn current(&self) -> &Token {
        // `lex` always ends with `Eof`, and `bump` never moves past it.
        &self.toks[self.pos.min(self.toks.len().saturating_sub(1))]
    }

    pub fn peek(&self) -> &Tok {
        &self.current().tok
    }

    pub fn offset(&self) -> usize {
        self.current().start
    }

    pub fn bump(&mut self) -> Tok {
        let t = self.peek().clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }

    pub fn error(&self, message: impl Into<String>) -> ParseError {
        ParseError::new(self.input, self.offset(), message)
    }

    /// The current token as error messages name it, e.g. `'~'` or `atom 'a'`.
    pub fn describe(&self) -> String {
        let t = self.current();
        let text = self.input.get(t.start..t.end).unwrap_or("");
        t.tok.describe(text)
    }

    pub fn expected(&self, what: &str) -> ParseError {
        self.error(format!("expected {what} but found {}", self.describe()))
    }

    pub fn expect_eof(&self) -> Result<(), ParseError> {
        match self.peek() {
            Tok::Eof => Ok(()),
            Tok::PostNeg | Tok::PostPos => {
                Err(self.error(format!("{} may only follow an atom", self.describe())))
            }
            _ => Err(self.expected("an operator or end of input")),
        }
    }

    pub fn count_node(&mut self, depth: usize) -> Result<(), ParseError> {
        self.count_nodes(1, depth)
    }

    fn count_nodes(&mut self, n: usize, depth: usize) -> Result<(), ParseError> {
        self.nodes = self.nodes.saturating_add(n);
        if self.nodes > MAX_NODES {
            return Err(self.error(format!("formula has more than {MAX_NODES} nodes")));
        }
        if depth > MAX_DEPTH {
            return Err(self.error(format!("formula nested deeper than {MAX_DEPTH} levels")));
        }
        Ok(())
    }

    /// Parses a predicate instance's parameter list after its name; the current token is '('.
    pub fn params(&mut self) -> Result<Vec<f64>, ParseError> {
        self.bump(); // '('
        let mut params = Vec::new();
        loop {
            match self.peek().clone() {
                Tok::Number(text) => {
                    let v: f64 = text
                        .parse()
                        .map_err(|_| self.error(format!("malformed number '{text}'")))?;
                    if !v.is_finite() {
                        return Err(self.error(format!("parameter '{text}' is not finite")));
                    }
                    params.push(v);
                    self.bump();
                }
                _ => return Err(self.expected("a numeric parameter")),
            }
            match self.peek() {
                Tok::Comma => {
                    self.bump();
                }
                Tok::RParen => {
                    self.bump();
                    return Ok(params);
                }
                _ => return Err(self.expected("',' or ')'")),
            }
        }
    }

    /// An atom after its name token: the name, its parameters if any, and Wring's `=0`/`=1`
    /// suffix (`p=0` is `!p`).
    pub fn atom(&mut self, name: String) -> Result<(Proposition, bool), ParseError> {
        let params = if *self.peek() == Tok::LParen {
            self.params()?
        } else {
            Vec::new()
        };
        let negated = match self.peek() {
            Tok::PostNeg => {
                self.bump();
                true
            }
            Tok::PostPos => {
                self.bump();
                false
            }
            _ => false,
        };
        Ok((Proposition { name, params }, negated))
    }

    fn expr(&mut self, min_bp: u8, depth: usize) -> Result<Parsed<Ltl>, ParseError> {
        if depth > MAX_DEPTH {
            return Err(self.error(format!("formula nested deeper than {MAX_DEPTH} levels")));
        }
        let mut lhs = self.prefix(depth)?;
        while let Some((op, lbp, rbp)) = infix(self.peek()) {
            if lbp < min_bp {
                break;
            }
            self.bump();
            let rhs = self.expr(rbp, depth + 1)?;
            lhs = self.combine(op, lhs, rhs)?;
        }
        Ok(lhs)
    }

    fn combine(
        &mut self,
        op: Infix,
        lhs: Parsed<Ltl>,
        rhs: Parsed<Ltl>,
    ) -> Result<Parsed<Ltl>, ParseError> {
        let depth = lhs.depth.max(rhs.depth) + 1;
        let b = Box::new;
        let node = match op {
            Infix::And | Infix::Star | Infix::Or => {
                let is_and = !matches!(op, Infix::Or);
                match (lhs.node, lhs.open_chain) {
                    (Ltl::And(mut xs), true) if is_and => {
                        xs.push(rhs.node);
                        return Ok(Parsed {
                            node: Ltl::And(xs),
                            depth: lhs.depth.max(rhs.depth + 1),
                            open_chain: true,
                        });
                    }
                    (Ltl::Or(mut xs), true) if !is_and => {
                        xs.push(rhs.node);
                        return Ok(Parsed {
                            node: Ltl::Or(xs),
                            depth: lhs.depth.max(rhs.depth + 1),
                            open_chain: true,
                        });
                    }
                    (l, _) => {
                        self.count_node(depth)?;
                        let xs = vec![l, rhs.node];
                        return Ok(Parsed {
                            node: if is_and { Ltl::And(xs) } else { Ltl::Or(xs) },
                            depth,
                            open_chain: true,
                        });
                    }
                }
            }
            Infix::Implies => Ltl::Implies(b(lhs.node), b(rhs.node)),
            Infix::Equiv => Ltl::Equiv(b(lhs.node), b(rhs.node)),
            Infix::Xor => Ltl::Xor(b(lhs.node), b(rhs.node)),
            Infix::Until => Ltl::Until(b(lhs.node), b(rhs.node)),
            Infix::Release => Ltl::Release(b(lhs.node), b(rhs.node)),
            Infix::WeakUntil => Ltl::WeakUntil(b(lhs.node), b(rhs.node)),
            Infix::StrongRelease => Ltl::StrongRelease(b(lhs.node), b(rhs.node)),
        };
        self.count_node(depth)?;
        Ok(Parsed {
            node,
            depth,
            open_chain: false,
        })
    }

    fn prefix(&mut self, depth: usize) -> Result<Parsed<Ltl>, ParseError> {
        let leaf = |node| Parsed {
            node,
            depth: 1,
            open_chain: false,
        };
        let unary = |this: &mut Self, bp: u8, wrap: fn(Box<Ltl>) -> Ltl| {
            this.bump();
            let inner = this.expr(bp, depth + 1)?;
            let d = inner.depth + 1;
            this.count_node(d)?;
            Ok(Parsed {
                node: wrap(Box::new(inner.node)),
                depth: d,
                open_chain: false,
            })
        };
        let bounded = |this: &mut Self, which: Bounded| {
            let Some(Tok::Bracket(_)) = this.toks.get(this.pos + 1).map(|t| &t.tok) else {
                return None;
            };
            Some(this.bounded(which, depth))
        };
        match self.peek().clone() {
            Tok::Not => unary(self, BP_NOT, Ltl::Not),
            Tok::Next => {
                bounded(self, Bounded::Next).unwrap_or_else(|| unary(self, BP_X, Ltl::Next))
            }
            Tok::Finally => {
                bounded(self, Bounded::Finally).unwrap_or_else(|| unary(self, BP_FG, Ltl::Finally))
            }
            Tok::Globally => bounded(self, Bounded::Globally)
                .unwrap_or_else(|| unary(self, BP_FG, Ltl::Globally)),
            Tok::LParen => {
                self.bump();
                let inner = self.expr(0, depth + 1)?;
                if *self.peek() != Tok::RParen {
                    return Err(self.expected("')'"));
                }
                self.bump();
                Ok(Parsed {
                    open_chain: false,
                    ..inner
                })
            }
            Tok::True => {
                self.bump();
                self.count_node(1)?;
                Ok(leaf(Ltl::True))
            }
            Tok::False => {
                self.bump();
                self.count_node(1)?;
                Ok(leaf(Ltl::False))
            }
            Tok::Name(name) => {
                self.bump();
                self.count_node(1)?;
                let (p, negated) = self.atom(name)?;
                if negated {
                    self.count_node(2)?;
                    return Ok(Parsed {
                        node: Ltl::Not(Box::new(Ltl::Atom(p))),
                        depth: 2,
                        open_chain: false,
                    });
                }
                Ok(leaf(Ltl::Atom(p)))
            }
            Tok::Epsilon => Err(self.error("EPSILON is only allowed in reach-avoid sequences")),
            Tok::PostNeg | Tok::PostPos => {
                Err(self.error(format!("{} may only follow an atom", self.describe())))
            }
            _ => Err(self.expected("a formula (atom, constant, unary operator or '(')")),
        }
    }

    /// `X[n] f`, `F[n..m] f`, `G[n..m] f` and their unbounded forms, expanded into nested `X`
    /// as Spot does (its `nested_unop_range`); the current token is the operator.
    fn bounded(&mut self, which: Bounded, depth: usize) -> Result<Parsed<Ltl>, ParseError> {
        let op_text = match which {
            Bounded::Next => "X",
            Bounded::Finally => "F",
            Bounded::Globally => "G",
        };
        self.bump();
        let bound = match self.bump() {
            Tok::Bracket(b) => self.check_bound(which, op_text, &b)?,
            _ => return Err(self.expected("'['")),
        };
        let bp = if which == Bounded::Next { BP_X } else { BP_FG };
        let inner = self.expr(bp, depth + 1)?;
        let f = inner.node;
        let (size, depth_f) = (f.size(), inner.depth);
        // Count what the expansion adds before building it, so that `F[0..254] big` fails
        // cleanly instead of allocating.
        let (copies, extra, added_depth) = match bound.max {
            None => (1, bound.min + 1, bound.min + 1),
            Some(max) => {
                let span = max - bound.min;
                (span + 1, bound.min + 2 * span, bound.min + 2 * span)
            }
        };
        let new_nodes = (copies - 1).saturating_mul(size).saturating_add(extra);
        self.count_nodes(new_nodes, depth_f.saturating_add(added_depth))?;
        let join = |x: Ltl, y: Ltl| match which {
            Bounded::Globally => Ltl::And(vec![x, y]),
            _ => Ltl::Or(vec![x, y]),
        };
        let mut res = match bound.max {
            None if which == Bounded::Globally => Ltl::Globally(Box::new(f)),
            None => Ltl::Finally(Box::new(f)),
            Some(max) => {
                let mut r = f.clone();
                for _ in bound.min..max {
                    r = join(f.clone(), Ltl::Next(Box::new(r)));
                }
                r
            }
        };
        for _ in 0..bound.min {
            res = Ltl::Next(Box::new(res));
        }
        Ok(Parsed {
            node: res,
            depth: depth_f + added_depth,
            open_chain: false,
        })
    }

    /// The bracket forms Spot accepts after each operator: `X[n]`, `X[!]`, `X[n!]`;
    /// `F`/`G` with `[n..m]`, `[n..]` (also `:` `,` `to` as separators, `$` or `inf` for no
    /// upper bound, `!]` for the strong variant).
    fn check_bound(&self, which: Bounded, op: &str, b: &Bracket) -> Result<Bound, ParseError> {
        let at = self.pos.checked_sub(1).and_then(|i| self.toks.get(i));
        let err = |m: String| ParseError::new(self.input, at.map_or(0, |t| t.start), m);
        match which {
            Bounded::Next => match (b.min, b.range) {
                (Some(n), false) => Ok(Bound {
                    min: n as usize,
                    max: Some(n as usize),
                }),
                (None, false) if b.strong => Ok(Bound {
                    min: 1,
                    max: Some(1),
                }),
                (None, false) => Err(err(format!(
                    "{op}[ ] needs a count, e.g. X[3] (X[] is X G, written without a space)"
                ))),
                _ => Err(err(format!(
                    "{op}[…] takes one count, e.g. X[3]; for a range use F[n..m] or G[n..m]"
                ))),
            },
            Bounded::Finally | Bounded::Globally => match (b.min, b.range, b.max) {
                (Some(n), true, Some(m)) if m < n => {
                    Err(err(format!("reversed range {op}[{n}..{m}]")))
                }
                (Some(n), true, max) => Ok(Bound {
                    min: n as usize,
                    max: max.map(|m| m as usize),
                }),
                (Some(n), false, _) => Err(err(format!(
                    "{op}[{n}] expects two bounds, e.g. {op}[{n}..{n}] or {op}[{n}..]"
                ))),
                _ => Err(err(format!("{op}[…] expects two bounds, e.g. {op}[1..3]"))),
            },
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Printer

fn prec(f: &Ltl) -> u8 {
    match f {
        Ltl::Implies(..) | Ltl::Equiv(..) => BP_IMPLIES,
        Ltl::Or(_) => BP_OR,
        Ltl::Xor(..) => BP_XOR,
        Ltl::And(_) => BP_AND,
        Ltl::Until(..) | Ltl::Release(..) | Ltl::WeakUntil(..) | Ltl::StrongRelease(..) => {
            BP_TEMPORAL
        }
        // Prefix operators and atoms never need parentheses as operands of binary operators.
        _ => u8::MAX,
    }
}

fn write_operand(f: &mut fmt::Formatter<'_>, x: &Ltl, parens: bool) -> fmt::Result {
    if parens {
        write!(f, "({x})")
    } else {
        write!(f, "{x}")
    }
}

impl fmt::Display for Ltl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let me = prec(self);
        let binary = |f: &mut fmt::Formatter<'_>, a: &Ltl, op: &str, b: &Ltl, right_assoc: bool| {
            // Left operand: parenthesise looser ones, and equal ones for right-assoc operators.
            let pa = prec(a) < me || (right_assoc && prec(a) == me);
            // Right operand: parenthesise looser ones, and equal ones for left-assoc operators.
            let pb = prec(b) < me || (!right_assoc && prec(b) == me);
            write_operand(f, a, pa)?;
            write!(f, " {op} ")?;
            write_operand(f, b, pb)
        };
        let unary = |f: &mut fmt::Formatter<'_>, op: &str, a: &Ltl| {
            // Operands of prefix operators bind tighter than any binary operator.
            f.write_str(op)?;
            write_operand(f, a, prec(a) != u8::MAX)
        };
        match self {
            Ltl::True => f.write_str("true"),
            Ltl::False => f.write_str("false"),
            Ltl::Atom(p) => write!(f, "{p}"),
            Ltl::Not(a) => unary(f, "!", a),
            Ltl::Next(a) => unary(f, "X ", a),
            Ltl::Finally(a) => unary(f, "F ", a),
            Ltl::Globally(a) => unary(f, "G ", a),
            Ltl::And(xs) | Ltl::Or(xs) => {
                let op = if matches!(self, Ltl::And(_)) {
                    " & "
                } else {
                    " | "
                };
                if xs.is_empty() {
                    return f.write_str(if matches!(self, Ltl::And(_)) {
                        "true"
                    } else {
                        "false"
                    });
                }
                for (i, x) in xs.iter().enumerate() {
                    if i > 0 {
                        f.write_str(op)?;
                    }
                    // Nested n-ary nodes of the same kind keep their own parentheses.
                    write_operand(f, x, prec(x) <= me)?;
                }
                Ok(())
            }
            Ltl::Xor(a, b) => binary(f, a, "xor", b, false),
            Ltl::Implies(a, b) => binary(f, a, "->", b, true),
            Ltl::Equiv(a, b) => binary(f, a, "<->", b, true),
            Ltl::Until(a, b) => binary(f, a, "U", b, true),
            Ltl::Release(a, b) => binary(f, a, "R", b, true),
            Ltl::WeakUntil(a, b) => binary(f, a, "W", b, true),
            Ltl::StrongRelease(a, b) => binary(f, a, "M", b, true),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Ltl {
        parse_ltl(s).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn precedence_follows_spot() {
        assert_eq!(p("a -> b <-> c"), p("a -> (b <-> c)"));
        assert_eq!(p("a | b & c"), p("a | (b & c)"));
        assert_eq!(p("a & b U c"), p("a & (b U c)"));
        assert_eq!(p("a U b U c"), p("a U (b U c)"));
        assert_eq!(p("F a U b"), p("(F a) U b"));
        assert_eq!(p("!a U b"), p("(!a) U b"));
        assert_eq!(p("X a & b"), p("(X a) & b"));
        assert_eq!(p("a xor b | c"), p("(a xor b) | c"));
        assert_eq!(p("a && b || c"), p("(a & b) | c"));
        assert_eq!(p("GF a"), p("G F a"));
        assert_eq!(p("[]<> a"), p("G F a"));
        assert_eq!(
            p("1 -> 0"),
            Ltl::Implies(Box::new(Ltl::True), Box::new(Ltl::False))
        );
    }

    #[test]
    fn predicate_instances() {
        let f = p("F pos(0.1,-0.5,0.9) & !loc(3, 17) U rad(.45)");
        let props = f.propositions();
        assert_eq!(props.len(), 3);
        assert_eq!(props[0], Proposition::instance("pos", vec![0.1, -0.5, 0.9]));
        assert_eq!(props[1], Proposition::instance("loc", vec![3.0, 17.0]));
        assert_eq!(props[2], Proposition::instance("rad", vec![0.45]));
        assert_eq!(
            p("\"my atom\" & b").propositions()[0],
            Proposition::atom("my atom")
        );
    }

    #[test]
    fn errors_point_at_the_problem() {
        let e = parse_ltl("F (a U").unwrap_err();
        assert_eq!(e.offset, 6);
        assert!(e.message.contains("expected a formula"), "{}", e.message);
        let shown = e.to_string();
        assert!(shown.ends_with("  F (a U\n        ^"), "{shown}");
        let e = parse_ltl("a & (b | c").unwrap_err();
        assert!(e.message.contains("expected ')'"), "{}", e.message);
        let e = parse_ltl("pos(1,a)").unwrap_err();
        assert!(e.message.contains("numeric parameter"), "{}", e.message);
        assert_eq!(e.column(), 7);
        assert!(
            parse_ltl("a b")
                .unwrap_err()
                .message
                .contains("end of input")
        );
        assert!(
            parse_ltl("\"abc")
                .unwrap_err()
                .message
                .contains("unterminated")
        );
        assert!(
            parse_ltl("a # b")
                .unwrap_err()
                .message
                .contains("unexpected character")
        );
        assert!(
            parse_ltl("")
                .unwrap_err()
                .message
                .contains("found end of input")
        );
    }

    #[test]
    fn limits_give_errors_not_overflows() {
        let deep = format!("{}a{}", "(".repeat(100_000), ")".repeat(100_000));
        assert!(
            parse_ltl(&deep)
                .unwrap_err()
                .message
                .contains("nested deeper")
        );
        let nots = format!("{}a", "!".repeat(100_000));
        assert!(
            parse_ltl(&nots)
                .unwrap_err()
                .message
                .contains("nested deeper")
        );
        let xs = format!("{}a", "X ".repeat(100_000));
        assert!(parse_ltl(&xs).is_err());
        let wide = vec!["a"; 200_000].join(" & ");
        assert!(parse_ltl(&wide).unwrap_err().message.contains("nodes"));
        let long_ok = vec!["a"; 10_000].join(" & ");
        assert!(parse_ltl(&long_ok).is_ok());
    }

    #[test]
    fn map_atoms_binds_placeholders() {
        let f = p("F (pos0 & X !pos1) U pos0");
        let g = f.map_atoms(&mut |a| match a.name.as_str() {
            "pos0" => Ltl::Atom(Proposition::instance("pos", vec![0.1, 0.2, 0.3])),
            _ => Ltl::Atom(a.clone()),
        });
        assert_eq!(g, p("F (pos(0.1,0.2,0.3) & X !pos1) U pos(0.1,0.2,0.3)"));
    }

    #[test]
    fn display_round_trips() {
        for s in [
            "F (at0 & F (at1 & F at2))",
            "!(xy0 & xy1) U ((xy2 & xy3) & (!(xy4 & xy5) U (xy0 & xy1)))",
            "((a | b) -> (!c U d)) U c",
            "(a -> b) -> c",
            "a -> b -> c",
            "(a U b) U c",
            "X !a | G F pos(0.3,-0.1,0.8)",
            "(a & b) & c",
            "a xor (b xor c)",
            "!(a R b) M (c W d)",
            "\"F\" & \"a b\"",
        ] {
            let f = p(s);
            let printed = f.to_string();
            assert_eq!(p(&printed), f, "{s} printed as {printed}");
        }
    }
}
