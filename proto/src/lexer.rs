//! Spot's lexical rules for LTL and Boolean formulae, and PlatoLTL's predicate instances.
//!
//! The rules follow Spot's scanner (`spot/parsetl/scantl.ll`), which is not context-free in two
//! places, both decided by whether the previous token ends an operand:
//!
//! - **Expecting an operand** (at the start, after an operator or `(`): an atom cannot start
//!   with `F`, `G` or `X` unless a digit follows, so `GFa` is `G F a`, `XXb` is `X X b` and `F0`,
//!   `G1x`, `X2` are atoms. A word that starts with `U`, `R`, `V`, `W` or `M` is an atom (`Ua`),
//!   but the single letters are operators.
//! - **After an operand** (an atom, a quoted name or `)`): another atom cannot follow, so a word
//!   starting with `U`, `R`, `V`, `W`, `M` (or `F`, `G`, `X`) is that operator glued to what
//!   follows: `a Ub` is `a U b`, `(a)Rb` is `(a) R b`.
//!
//! Constants and keywords win over atoms of the same length, atoms win when longer (flex's
//! longest-match rule): `true`/`false` in any letter case and `1`/`0` are constants, `TRUEx` is
//! an atom; `xor` is an operator. Quoted names (`"x y"`) may hold any character, `\` escaping
//! the next one. Comments `/* … */` nest.
//!
//! Bounded operators are lexed as one [`Bracket`] token after `X`, `F` or `G` (`X[3]`,
//! `F[1..3]`, `G[2:4]`, `F[2..]`, `X[!]`); `X[]` is `X` followed by `[]`, i.e. `X G`.
//!
//! Predicate instances are PlatoLTL's extension: a name directly followed by a parenthesised
//! list of numbers, `pos(0.3,-0.1,0.8)`, lexed as name, `(`, numbers, `,`, `)`. Numbers exist
//! only there; elsewhere `1` and `0` are the constants and other digits are errors, as in Spot.
//!
//! Spot's PSL extensions (SEREs in braces, `;`, `:`, `[*…]`, `[=…]`, `[->…]`, `|->`, `[]->`,
//! `<>->`, SVA's `##`, `first_match`) are rejected with a message that says so.

use crate::ltl::{MAX_INPUT_BYTES, ParseError};

/// A token of the LTL and Boolean grammars.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tok {
    Name(String),
    /// A parameter of a predicate instance (only inside its parentheses).
    Number(String),
    LParen,
    RParen,
    Comma,
    Not,
    And,
    /// `*`: Wring's conjunction, binding tighter than `&` (as in Spot).
    Star,
    Or,
    Xor,
    Implies,
    Equiv,
    /// `X`, `()`, `○`, and the strong next `Ⓧ` (the same operator on infinite words).
    Next,
    Finally,
    Globally,
    Until,
    Release,
    WeakUntil,
    StrongRelease,
    True,
    False,
    /// Wring's `=0` after an atom: its negation.
    PostNeg,
    /// Wring's `=1` after an atom: the atom itself.
    PostPos,
    /// The `[…]` of `X[n]`, `F[n..m]`, `G[n..m]`, directly after the operator.
    Bracket(Bracket),
    /// `EPSILON`, meaningful only in Boolean formulae of reach-avoid sequences.
    Epsilon,
    Eof,
}

/// The contents of a bounded operator's brackets, as written; the parser checks which forms
/// the operator takes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Bracket {
    /// The number before the separator (or the only one).
    pub min: Option<u32>,
    /// Whether a separator (`..`, `:`, `,`, `to`) was written.
    pub range: bool,
    /// The number after the separator; `None` with `range` means unbounded (`F[2..]`,
    /// `F[2..$]`, `F[2:inf]`).
    pub max: Option<u32>,
    /// Closed by `!]`: the strong variant, equal to the weak one on infinite words.
    pub strong: bool,
}

/// The largest count Spot accepts in brackets (its repetition bound is 8-bit, 255 meaning
/// unbounded).
pub(crate) const MAX_REPETITION: u32 = 254;

/// A token with the byte range of its text in the input.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Token {
    pub tok: Tok,
    pub start: usize,
    pub end: usize,
}

/// Splits `input` into tokens. The last token is always `Eof`.
pub(crate) fn lex(input: &str) -> Result<Vec<Token>, ParseError> {
    if input.len() > MAX_INPUT_BYTES {
        return Err(ParseError::new(
            input,
            MAX_INPUT_BYTES,
            format!("input longer than {MAX_INPUT_BYTES} bytes"),
        ));
    }
    let mut lexer = Lexer {
        input,
        bytes: input.as_bytes(),
        i: 0,
        after_operand: false,
        toks: Vec::new(),
    };
    lexer.run()?;
    Ok(lexer.toks)
}

struct Lexer<'a> {
    input: &'a str,
    bytes: &'a [u8],
    i: usize,
    /// Spot's `not_prop` start condition: the last token ended an operand.
    after_operand: bool,
    toks: Vec<Token>,
}

/// Symbols, longest first where one is a prefix of another. `None`: a PSL operator.
const SYMBOLS: &[(&str, Option<Tok>)] = &[
    // PSL's suffix implications: a box, a diamond or `|` glued to an arrow.
    ("[]-->", None),
    ("[]->", None),
    ("[]=>", None),
    ("[]→", None),
    ("[]⇒", None),
    ("□-->", None),
    ("□->", None),
    ("□=>", None),
    ("□→", None),
    ("□⇒", None),
    ("<>-->", None),
    ("<>->", None),
    ("<>=>", None),
    ("<>→", None),
    ("<>⇒", None),
    ("◇->", None),
    ("◇=>", None),
    ("◇→", None),
    ("◇⇒", None),
    ("|-->", None),
    ("|->", None),
    ("|=>", None),
    ("|→", None),
    ("|⇒", None),
    ("↦", None),
    ("⤇", None),
    ("##", None),
    ("[*", None),
    ("[+]", None),
    ("[:", None),
    ("[=", None),
    ("[-", None),
    ("[→", None),
    ("{", None),
    ("}", None),
    (";", None),
    (":", None),
    ("<-->", Some(Tok::Equiv)),
    ("<->", Some(Tok::Equiv)),
    ("<=>", Some(Tok::Equiv)),
    ("↔", Some(Tok::Equiv)),
    ("⇔", Some(Tok::Equiv)),
    ("-->", Some(Tok::Implies)),
    ("->", Some(Tok::Implies)),
    ("=>", Some(Tok::Implies)),
    ("→", Some(Tok::Implies)),
    ("⟶", Some(Tok::Implies)),
    ("⇒", Some(Tok::Implies)),
    ("⟹", Some(Tok::Implies)),
    ("<>", Some(Tok::Finally)),
    ("◇", Some(Tok::Finally)),
    ("⋄", Some(Tok::Finally)),
    ("♢", Some(Tok::Finally)),
    ("[]", Some(Tok::Globally)),
    ("□", Some(Tok::Globally)),
    ("⬜", Some(Tok::Globally)),
    ("◻", Some(Tok::Globally)),
    ("()", Some(Tok::Next)),
    ("○", Some(Tok::Next)),
    ("◯", Some(Tok::Next)),
    ("Ⓧ", Some(Tok::Next)),
    ("(", Some(Tok::LParen)),
    (")", Some(Tok::RParen)),
    ("!", Some(Tok::Not)),
    ("~", Some(Tok::Not)),
    ("¬", Some(Tok::Not)),
    ("||", Some(Tok::Or)),
    ("|", Some(Tok::Or)),
    ("+", Some(Tok::Or)),
    ("\\/", Some(Tok::Or)),
    ("∨", Some(Tok::Or)),
    ("∪", Some(Tok::Or)),
    ("&&", Some(Tok::And)),
    ("&", Some(Tok::And)),
    ("/\\", Some(Tok::And)),
    ("∧", Some(Tok::And)),
    ("∩", Some(Tok::And)),
    ("*", Some(Tok::Star)),
    ("^", Some(Tok::Xor)),
    ("⊕", Some(Tok::Xor)),
    ("=0", Some(Tok::PostNeg)),
    ("=1", Some(Tok::PostPos)),
    // Combining overline and macron after an atom: its negation.
    ("\u{305}", Some(Tok::PostNeg)),
    ("\u{304}", Some(Tok::PostNeg)),
    ("0", Some(Tok::False)),
    ("1", Some(Tok::True)),
];

fn is_word_byte(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_' || c == b'.'
}

impl<'a> Lexer<'a> {
    fn at(&self, i: usize) -> u8 {
        self.bytes.get(i).copied().unwrap_or(0)
    }

    fn error(&self, offset: usize, message: impl Into<String>) -> ParseError {
        ParseError::new(self.input, offset, message)
    }

    fn push(&mut self, tok: Tok, start: usize, end: usize) {
        // Spot's start conditions: atoms, quoted names and `)` end an operand; a Wring suffix
        // keeps the state; everything else expects an operand next.
        match tok {
            Tok::Name(_) | Tok::RParen => self.after_operand = true,
            Tok::PostNeg | Tok::PostPos => {}
            _ => self.after_operand = false,
        }
        self.toks.push(Token { tok, start, end });
        self.i = end;
    }

    fn run(&mut self) -> Result<(), ParseError> {
        loop {
            self.skip_blanks()?;
            let start = self.i;
            if start >= self.bytes.len() {
                self.toks.push(Token {
                    tok: Tok::Eof,
                    start,
                    end: start,
                });
                return Ok(());
            }
            let c = self.bytes[start];
            if c == b'"' {
                self.quoted_name()?;
                self.parameters()?;
            } else if c.is_ascii_alphabetic() || c == b'_' || c == b'.' {
                self.word()?;
            } else {
                self.symbol()?;
            }
        }
    }

    /// Skips whitespace and (nested) comments.
    fn skip_blanks(&mut self) -> Result<(), ParseError> {
        loop {
            while self.i < self.bytes.len() && self.bytes[self.i].is_ascii_whitespace() {
                self.i += 1;
            }
            if !(self.at(self.i) == b'/' && self.at(self.i + 1) == b'*') {
                return Ok(());
            }
            let open = self.i;
            let mut depth = 0usize;
            while self.i < self.bytes.len() {
                if self.at(self.i) == b'/' && self.at(self.i + 1) == b'*' {
                    depth += 1;
                    self.i += 2;
                } else if self.at(self.i) == b'*' && self.at(self.i + 1) == b'/' {
                    depth -= 1;
                    self.i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    self.i += 1;
                }
            }
            if depth > 0 {
                return Err(self.error(open, "unclosed comment"));
            }
        }
    }

    fn symbol(&mut self) -> Result<(), ParseError> {
        let start = self.i;
        let rest = &self.input[start..];
        for (text, tok) in SYMBOLS {
            if !rest.starts_with(text) {
                continue;
            }
            let Some(tok) = tok else {
                return Err(self.error(
                    start,
                    format!(
                        "'{text}' is PSL/SERE syntax, which is not supported (LTL only; \
                         see deploy/AUTOMATON_API.md)"
                    ),
                ));
            };
            self.push(tok.clone(), start, start + text.len());
            return Ok(());
        }
        let ch = rest.chars().next().unwrap_or('?');
        let hint = if ch.is_ascii_digit() {
            " (numbers appear only as parameters of predicate instances; the constants are 1 \
             and 0)"
        } else {
            ""
        };
        Err(self.error(start, format!("unexpected character '{ch}'{hint}")))
    }

    /// A run of letters, digits, `_` and `.`: atoms, constants, keywords and operator letters,
    /// by Spot's rules (see the module documentation).
    fn word(&mut self) -> Result<(), ParseError> {
        let start = self.i;
        let mut end = start;
        while end < self.bytes.len() && is_word_byte(self.bytes[end]) {
            end += 1;
        }
        let word = &self.input[start..end];
        let c0 = self.bytes[start];
        let second = self.at(start + 1);
        let fgx = |c: u8| matches!(c, b'F' | b'G' | b'X');
        // The longest atom Spot's rules allow here.
        let atom_len = if self.after_operand {
            if fgx(c0) || matches!(c0, b'M' | b'R' | b'U' | b'V' | b'W') {
                0
            } else if word.len() >= 2 && !fgx(second) {
                word.len()
            } else {
                1
            }
        } else if fgx(c0) && !second.is_ascii_digit() {
            0
        } else {
            word.len()
        };
        // Keywords and operator letters, with their lengths; they win ties with atoms.
        let lower = |n: usize| word.get(..n).map(str::to_ascii_lowercase);
        let keyword = if lower(5).as_deref() == Some("false") {
            Some((Tok::False, 5))
        } else if lower(4).as_deref() == Some("true") {
            Some((Tok::True, 4))
        } else if word.starts_with("first_match") {
            if atom_len <= 11 {
                return Err(self.error(
                    start,
                    "'first_match' is PSL/SERE syntax, which is not supported (LTL only)",
                ));
            }
            None
        } else if word.starts_with("xor") {
            Some((Tok::Xor, 3))
        } else {
            match c0 {
                b'F' => Some((Tok::Finally, 1)),
                b'G' => Some((Tok::Globally, 1)),
                b'X' => Some((Tok::Next, 1)),
                b'U' => Some((Tok::Until, 1)),
                b'R' | b'V' => Some((Tok::Release, 1)),
                b'W' => Some((Tok::WeakUntil, 1)),
                b'M' => Some((Tok::StrongRelease, 1)),
                _ => None,
            }
        };
        match keyword {
            Some((tok, len)) if len >= atom_len => {
                let is_temporal_prefix = matches!(tok, Tok::Next | Tok::Finally | Tok::Globally);
                self.push(tok, start, start + len);
                if is_temporal_prefix {
                    self.bracket()?;
                }
            }
            _ if atom_len == 0 => {
                // Unreachable by the rules above (a keyword always exists when no atom can
                // start here), but an error beats a panic.
                return Err(self.error(start, format!("unexpected word '{word}'")));
            }
            _ => {
                let name = &word[..atom_len];
                let tok = if name == "EPSILON" {
                    Tok::Epsilon
                } else {
                    Tok::Name(name.to_string())
                };
                let is_name = matches!(tok, Tok::Name(_));
                self.push(tok, start, start + atom_len);
                if is_name {
                    self.parameters()?;
                }
            }
        }
        Ok(())
    }

    /// A quoted name: any characters up to the closing quote, `\` taking the next one
    /// literally (Spot's rule).
    fn quoted_name(&mut self) -> Result<(), ParseError> {
        let start = self.i;
        let mut name = String::new();
        let mut j = start + 1;
        loop {
            let Some(ch) = self.input[j..].chars().next() else {
                return Err(self.error(start, "unterminated quoted name"));
            };
            j += ch.len_utf8();
            match ch {
                '"' => break,
                '\\' => {
                    let Some(next) = self.input[j..].chars().next() else {
                        return Err(self.error(start, "unterminated quoted name"));
                    };
                    name.push(next);
                    j += next.len_utf8();
                }
                c => name.push(c),
            }
        }
        self.push(Tok::Name(name), start, j);
        Ok(())
    }

    /// After a name: its parameter list, if a `(` follows (PlatoLTL's predicate instances).
    /// Numbers are lexed only here; anything else ends the list and the parser reports it.
    fn parameters(&mut self) -> Result<(), ParseError> {
        let mut j = self.i;
        while j < self.bytes.len() && self.bytes[j].is_ascii_whitespace() {
            j += 1;
        }
        if self.at(j) != b'(' {
            return Ok(());
        }
        self.push(Tok::LParen, j, j + 1);
        loop {
            while self.i < self.bytes.len() && self.bytes[self.i].is_ascii_whitespace() {
                self.i += 1;
            }
            let start = self.i;
            match self.at(start) {
                b',' => self.push(Tok::Comma, start, start + 1),
                b')' => {
                    self.push(Tok::RParen, start, start + 1);
                    return Ok(());
                }
                _ => match self.number_len(start) {
                    Some(len) => {
                        let text = self.input[start..start + len].to_string();
                        self.push(Tok::Number(text), start, start + len);
                    }
                    // Not a parameter: the parser says what was expected.
                    None => return Ok(()),
                },
            }
        }
    }

    /// Length of a decimal number (optional sign, digits, fraction, exponent) at `i`.
    fn number_len(&self, i: usize) -> Option<usize> {
        let digits = |mut j: usize| {
            while self.at(j).is_ascii_digit() {
                j += 1;
            }
            j
        };
        let mut j = i;
        if matches!(self.at(j), b'+' | b'-') {
            j += 1;
        }
        let int_end = digits(j);
        let mut end = int_end;
        if self.at(end) == b'.' {
            end = digits(end + 1);
        }
        // At least one digit before or after the point.
        if int_end == j && end <= int_end + 1 {
            return None;
        }
        if matches!(self.at(end), b'e' | b'E') {
            let mut k = end + 1;
            if matches!(self.at(k), b'+' | b'-') {
                k += 1;
            }
            if self.at(k).is_ascii_digit() {
                end = digits(k);
            }
        }
        Some(end - i)
    }

    /// After `X`, `F` or `G`: `[…]` (possibly after whitespace) is its bound, unless it is `[]`
    /// (then `X[] a` is `X G a`, as in Spot).
    fn bracket(&mut self) -> Result<(), ParseError> {
        let mut j = self.i;
        while j < self.bytes.len() && self.bytes[j].is_ascii_whitespace() {
            j += 1;
        }
        if self.at(j) != b'[' || self.at(j + 1) == b']' {
            return Ok(());
        }
        let open = j;
        j += 1;
        // number? (separator number?)? then `]` or `!]`
        let mut items: Vec<(usize, BracketItem)> = Vec::new();
        let strong = loop {
            while self.at(j).is_ascii_whitespace() {
                j += 1;
            }
            let rest = &self.input[j..];
            let c = self.at(j);
            if c == b']' {
                j += 1;
                break false;
            } else if rest.starts_with("!]") {
                j += 2;
                break true;
            } else if c.is_ascii_digit() {
                let s = j;
                while self.at(j).is_ascii_digit() {
                    j += 1;
                }
                let text = &self.input[s..j];
                let n = match text.parse::<u64>() {
                    Ok(n) if n <= u64::from(MAX_REPETITION) => n as u32,
                    _ => {
                        return Err(self.error(
                            s,
                            format!(
                                "{text} exceeds the maximum supported repetition \
                                 ({MAX_REPETITION})"
                            ),
                        ));
                    }
                };
                items.push((s, BracketItem::Num(n)));
            } else if rest.starts_with("..") {
                items.push((j, BracketItem::Sep));
                j += 2;
            } else if c == b':' || c == b',' {
                items.push((j, BracketItem::Sep));
                j += 1;
            } else if rest.starts_with("to") {
                items.push((j, BracketItem::Sep));
                j += 2;
            } else if c == b'$' {
                items.push((j, BracketItem::Unbounded));
                j += 1;
            } else if rest.starts_with("inf") {
                items.push((j, BracketItem::Unbounded));
                j += 3;
            } else if j >= self.bytes.len() {
                return Err(self.error(open, "missing closing bracket ']'"));
            } else {
                let ch = rest.chars().next().unwrap_or('?');
                return Err(self.error(
                    j,
                    format!("unexpected '{ch}' in brackets (expected a number, '..' or ']')"),
                ));
            }
        };
        use BracketItem::{Num, Sep, Unbounded};
        let shape: Vec<&BracketItem> = items.iter().map(|(_, it)| it).collect();
        let b = match shape.as_slice() {
            [] => (None, false, None),
            [Num(n)] => (Some(*n), false, None),
            [Num(n), Sep] | [Num(n), Sep, Unbounded] => (Some(*n), true, None),
            [Num(n), Sep, Num(m)] => (Some(*n), true, Some(*m)),
            [Sep, ..] => {
                return Err(self.error(
                    items[0].0,
                    "a bound starts with its first number, e.g. F[0..3]",
                ));
            }
            _ => {
                let at = items.get(1).map_or(open, |(o, _)| *o);
                return Err(self.error(at, "malformed bound (expected [n], [n..m] or [n..])"));
            }
        };
        let tok = Tok::Bracket(Bracket {
            min: b.0,
            range: b.1,
            max: b.2,
            strong,
        });
        self.push(tok, open, j);
        Ok(())
    }
}

enum BracketItem {
    Num(u32),
    Sep,
    Unbounded,
}

impl Tok {
    /// How an error message names the token whose text is `text`.
    pub(crate) fn describe(&self, text: &str) -> String {
        match self {
            Tok::Name(n) => format!("atom '{n}'"),
            Tok::Number(n) => format!("number '{n}'"),
            Tok::Eof => "end of input".into(),
            _ => format!("'{text}'"),
        }
    }
}
