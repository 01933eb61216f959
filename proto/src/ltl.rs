//! LTL formulae in Spot's syntax: the abstract syntax tree, a parser and a printer.
//!
//! Grammar, from the loosest to the tightest binding (as in Spot's `parse.yy`):
//!
//! | operators | associativity |
//! |---|---|
//! | `->` `=>` `-->`, `<->` `<=>` `<-->` | right |
//! | `\|` `\|\|` `\/` | left |
//! | `xor` `^` | left |
//! | `&` `&&` `/\` | left |
//! | `U` `R` `W` `M` | right |
//! | prefix `F` `<>`, `G` `[]` | — |
//! | prefix `X` | — |
//! | prefix `!` `~` | — |
//!
//! Constants are `true`, `false`, `1` and `0`. Atoms are identifiers (`[A-Za-z_][A-Za-z0-9_.]*`),
//! "quoted names", or predicate instances `name(p1, …, pn)` with numeric parameters. A bare run of
//! `F`, `G` and `X` such as `GF` is read as stacked operators.
//!
//! Parsing never panics and never overflows the stack: input size, node count and nesting depth
//! are bounded, and every error names its position with a caret.

use std::fmt;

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
    fn new(input: &str, offset: usize, message: impl Into<String>) -> Self {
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
// Lexer

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tok {
    Name(String),
    Number(String),
    LParen,
    RParen,
    Comma,
    Not,
    And,
    Or,
    Xor,
    Implies,
    Equiv,
    Next,
    Finally,
    Globally,
    Until,
    Release,
    WeakUntil,
    StrongRelease,
    True,
    False,
    /// `EPSILON`, meaningful only in Boolean formulae of reach-avoid sequences.
    Epsilon,
    Eof,
}

impl Tok {
    pub(crate) fn describe(&self) -> String {
        match self {
            Tok::Name(n) => format!("atom '{n}'"),
            Tok::Number(n) => format!("number '{n}'"),
            Tok::LParen => "'('".into(),
            Tok::RParen => "')'".into(),
            Tok::Comma => "','".into(),
            Tok::Not => "'!'".into(),
            Tok::And => "'&'".into(),
            Tok::Or => "'|'".into(),
            Tok::Xor => "'xor'".into(),
            Tok::Implies => "'->'".into(),
            Tok::Equiv => "'<->'".into(),
            Tok::Next => "'X'".into(),
            Tok::Finally => "'F'".into(),
            Tok::Globally => "'G'".into(),
            Tok::Until => "'U'".into(),
            Tok::Release => "'R'".into(),
            Tok::WeakUntil => "'W'".into(),
            Tok::StrongRelease => "'M'".into(),
            Tok::True => "'true'".into(),
            Tok::False => "'false'".into(),
            Tok::Epsilon => "'EPSILON'".into(),
            Tok::Eof => "end of input".into(),
        }
    }
}

/// Splits `input` into tokens with their byte offsets. The last token is always `Eof`.
pub(crate) fn lex(input: &str) -> Result<Vec<(Tok, usize)>, ParseError> {
    if input.len() > MAX_INPUT_BYTES {
        return Err(ParseError::new(
            input,
            MAX_INPUT_BYTES,
            format!("input longer than {MAX_INPUT_BYTES} bytes"),
        ));
    }
    let bytes = input.as_bytes();
    let mut toks = Vec::new();
    let mut i = 0;
    let at = |i: usize| bytes.get(i).copied().unwrap_or(0);
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let (tok, len) = match c {
            b'(' => (Tok::LParen, 1),
            b')' => (Tok::RParen, 1),
            b',' => (Tok::Comma, 1),
            b'!' | b'~' => (Tok::Not, 1),
            b'&' if at(i + 1) == b'&' => (Tok::And, 2),
            b'&' => (Tok::And, 1),
            b'|' if at(i + 1) == b'|' => (Tok::Or, 2),
            b'|' => (Tok::Or, 1),
            b'/' if at(i + 1) == b'\\' => (Tok::And, 2),
            b'\\' if at(i + 1) == b'/' => (Tok::Or, 2),
            b'^' => (Tok::Xor, 1),
            b'-' if at(i + 1) == b'>' => (Tok::Implies, 2),
            b'-' if at(i + 1) == b'-' && at(i + 2) == b'>' => (Tok::Implies, 3),
            b'=' if at(i + 1) == b'>' => (Tok::Implies, 2),
            b'<' if at(i + 1) == b'-' && at(i + 2) == b'>' => (Tok::Equiv, 3),
            b'<' if at(i + 1) == b'=' && at(i + 2) == b'>' => (Tok::Equiv, 3),
            b'<' if at(i + 1) == b'-' && at(i + 2) == b'-' && at(i + 3) == b'>' => (Tok::Equiv, 4),
            b'<' if at(i + 1) == b'>' => (Tok::Finally, 2),
            b'[' if at(i + 1) == b']' => (Tok::Globally, 2),
            b'"' => {
                let mut name = String::new();
                let mut j = i + 1;
                let mut closed = false;
                while j < bytes.len() {
                    match bytes[j] {
                        b'"' => {
                            closed = true;
                            j += 1;
                            break;
                        }
                        b'\\' if matches!(at(j + 1), b'"' | b'\\') => {
                            name.push(at(j + 1) as char);
                            j += 2;
                        }
                        _ => {
                            // Copy one whole UTF-8 character.
                            let ch = input[j..].chars().next().unwrap_or('\u{fffd}');
                            name.push(ch);
                            j += ch.len_utf8();
                        }
                    }
                }
                if !closed {
                    return Err(ParseError::new(input, start, "unterminated quoted name"));
                }
                if name.is_empty() {
                    return Err(ParseError::new(input, start, "empty quoted name"));
                }
                toks.push((Tok::Name(name), start));
                i = j;
                continue;
            }
            c if c.is_ascii_digit()
                || (c == b'.' && at(i + 1).is_ascii_digit())
                || ((c == b'-' || c == b'+')
                    && (at(i + 1).is_ascii_digit()
                        || (at(i + 1) == b'.' && at(i + 2).is_ascii_digit()))) =>
            {
                let mut j = i + 1;
                while j < bytes.len() && bytes[j].is_ascii_digit() {
                    j += 1;
                }
                if at(j) == b'.' {
                    j += 1;
                    while j < bytes.len() && bytes[j].is_ascii_digit() {
                        j += 1;
                    }
                }
                if matches!(at(j), b'e' | b'E')
                    && (at(j + 1).is_ascii_digit()
                        || (matches!(at(j + 1), b'+' | b'-') && at(j + 2).is_ascii_digit()))
                {
                    j += 2;
                    while j < bytes.len() && bytes[j].is_ascii_digit() {
                        j += 1;
                    }
                }
                (Tok::Number(input[i..j].to_string()), j - i)
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let mut j = i + 1;
                while j < bytes.len()
                    && (bytes[j].is_ascii_alphanumeric() || bytes[j] == b'_' || bytes[j] == b'.')
                {
                    j += 1;
                }
                let word = &input[i..j];
                let tok = match word {
                    "true" => Tok::True,
                    "false" => Tok::False,
                    "X" => Tok::Next,
                    "F" => Tok::Finally,
                    "G" => Tok::Globally,
                    "U" => Tok::Until,
                    "R" => Tok::Release,
                    "W" => Tok::WeakUntil,
                    "M" => Tok::StrongRelease,
                    "xor" => Tok::Xor,
                    "EPSILON" => Tok::Epsilon,
                    w if w.bytes().all(|b| matches!(b, b'F' | b'G' | b'X')) => {
                        // `GF`, `FG`, `XX`: stacked unary operators, as in Spot.
                        for (k, b) in w.bytes().enumerate() {
                            let t = match b {
                                b'F' => Tok::Finally,
                                b'G' => Tok::Globally,
                                _ => Tok::Next,
                            };
                            toks.push((t, i + k));
                        }
                        i = j;
                        continue;
                    }
                    w => Tok::Name(w.to_string()),
                };
                (tok, j - i)
            }
            _ => {
                let ch = input[i..].chars().next().unwrap_or('?');
                return Err(ParseError::new(
                    input,
                    start,
                    format!("unexpected character '{ch}'"),
                ));
            }
        };
        toks.push((tok, start));
        i += len;
    }
    toks.push((Tok::Eof, input.len()));
    Ok(toks)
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
    Until,
    Release,
    WeakUntil,
    StrongRelease,
}

const BP_IMPLIES: u8 = 1;
const BP_OR: u8 = 2;
const BP_XOR: u8 = 3;
const BP_AND: u8 = 4;
const BP_TEMPORAL: u8 = 5;
const BP_FG: u8 = 6;
const BP_X: u8 = 7;
const BP_NOT: u8 = 8;

fn infix(tok: &Tok) -> Option<(Infix, u8, u8)> {
    // (operator, left binding power, right binding power); right < left+1 means right-assoc.
    Some(match tok {
        Tok::Implies => (Infix::Implies, BP_IMPLIES, BP_IMPLIES),
        Tok::Equiv => (Infix::Equiv, BP_IMPLIES, BP_IMPLIES),
        Tok::Or => (Infix::Or, BP_OR, BP_OR + 1),
        Tok::Xor => (Infix::Xor, BP_XOR, BP_XOR + 1),
        Tok::And => (Infix::And, BP_AND, BP_AND + 1),
        Tok::Until => (Infix::Until, BP_TEMPORAL, BP_TEMPORAL),
        Tok::Release => (Infix::Release, BP_TEMPORAL, BP_TEMPORAL),
        Tok::WeakUntil => (Infix::WeakUntil, BP_TEMPORAL, BP_TEMPORAL),
        Tok::StrongRelease => (Infix::StrongRelease, BP_TEMPORAL, BP_TEMPORAL),
        _ => return None,
    })
}

pub(crate) struct Parser<'a> {
    pub input: &'a str,
    pub toks: &'a [(Tok, usize)],
    pub pos: usize,
    pub nodes: usize,
}

impl<'a> Parser<'a> {
    pub fn new(input: &'a str, toks: &'a [(Tok, usize)]) -> Self {
        Parser {
            input,
            toks,
            pos: 0,
            nodes: 0,
        }
    }

    pub fn peek(&self) -> &Tok {
        &self.toks[self.pos.min(self.toks.len() - 1)].0
    }

    pub fn offset(&self) -> usize {
        self.toks[self.pos.min(self.toks.len() - 1)].1
    }

    pub fn bump(&mut self) -> Tok {
        let t = self.peek().clone();
        if self.pos < self.toks.len() - 1 {
            self.pos += 1;
        }
        t
    }

    pub fn error(&self, message: impl Into<String>) -> ParseError {
        ParseError::new(self.input, self.offset(), message)
    }

    pub fn expected(&self, what: &str) -> ParseError {
        self.error(format!(
            "expected {what} but found {}",
            self.peek().describe()
        ))
    }

    pub fn expect_eof(&self) -> Result<(), ParseError> {
        if *self.peek() == Tok::Eof {
            Ok(())
        } else {
            Err(self.expected("an operator or end of input"))
        }
    }

    pub fn count_node(&mut self, depth: usize) -> Result<(), ParseError> {
        self.nodes += 1;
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
            Infix::And | Infix::Or => {
                let is_and = matches!(op, Infix::And);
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
        match self.peek().clone() {
            Tok::Not => unary(self, BP_NOT, Ltl::Not),
            Tok::Next => unary(self, BP_X, Ltl::Next),
            Tok::Finally => unary(self, BP_FG, Ltl::Finally),
            Tok::Globally => unary(self, BP_FG, Ltl::Globally),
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
            Tok::Number(n) if n == "1" || n == "0" => {
                self.bump();
                self.count_node(1)?;
                Ok(leaf(if n == "1" { Ltl::True } else { Ltl::False }))
            }
            Tok::Name(name) => {
                self.bump();
                self.count_node(1)?;
                let params = if *self.peek() == Tok::LParen {
                    self.params()?
                } else {
                    Vec::new()
                };
                Ok(leaf(Ltl::Atom(Proposition { name, params })))
            }
            Tok::Epsilon => Err(self.error("EPSILON is only allowed in reach-avoid sequences")),
            _ => Err(self.expected("a formula (atom, constant, unary operator or '(')")),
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
