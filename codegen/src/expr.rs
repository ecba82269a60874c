//! Scalar expressions of the spec language: parsing, name collection, numeric
//! evaluation and printing as Rust.
//!
//! Grammar (precedence from low to high):
//! `expr = term (('+'|'-') term)*`, `term = unary (('*'|'/') unary)*`,
//! `unary = '-' unary | power`, `power = atom ('^' unary)?`,
//! `atom = number | name | name '(' expr ')' | '(' expr ')'`.
//! Functions: `sqrt`, `sin`, `cos`; constant: `pi`. Powers are right-associative.

use std::collections::BTreeSet;
use std::fmt;

/// A parsed scalar expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A decimal literal, kept as written so that it can be folded exactly.
    Num(f64),
    /// The constant π.
    Pi,
    /// A parameter or coordinate name.
    Name(String),
    /// Negation.
    Neg(Box<Expr>),
    /// Sum.
    Add(Box<Expr>, Box<Expr>),
    /// Difference.
    Sub(Box<Expr>, Box<Expr>),
    /// Product.
    Mul(Box<Expr>, Box<Expr>),
    /// Quotient.
    Div(Box<Expr>, Box<Expr>),
    /// Power.
    Pow(Box<Expr>, Box<Expr>),
    /// A built-in function applied to one argument.
    Call(Func, Box<Expr>),
}

/// The built-in functions of the spec language.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Func {
    /// Square root.
    Sqrt,
    /// Sine (radians).
    Sin,
    /// Cosine (radians).
    Cos,
}

impl Func {
    fn name(self) -> &'static str {
        match self {
            Func::Sqrt => "sqrt",
            Func::Sin => "sin",
            Func::Cos => "cos",
        }
    }
}

/// Why an expression could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// Byte offset of the problem in the expression text.
    pub offset: usize,
    /// What was wrong.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at character {})", self.message, self.offset + 1)
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Op(char),
}

fn tokenize(src: &str) -> Result<Vec<(usize, Tok)>, ParseError> {
    let bytes = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i] as char;
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                let save = i;
                i += 1;
                if i < bytes.len() && (bytes[i] == b'+' || bytes[i] == b'-') {
                    i += 1;
                }
                if i < bytes.len() && bytes[i].is_ascii_digit() {
                    while i < bytes.len() && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                } else {
                    i = save;
                }
            }
            let text = &src[start..i];
            let value: f64 =
                text.parse().map_err(|_| ParseError { offset: start, message: format!("`{text}` is not a number") })?;
            out.push((start, Tok::Num(value)));
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            out.push((start, Tok::Ident(src[start..i].to_string())));
        } else if "+-*/^()".contains(c) {
            out.push((i, Tok::Op(c)));
            i += 1;
        } else {
            return Err(ParseError { offset: i, message: format!("unexpected character `{c}`") });
        }
    }
    Ok(out)
}

struct Parser {
    toks: Vec<(usize, Tok)>,
    pos: usize,
    end: usize,
}

impl Parser {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|(_, t)| t)
    }
    fn offset(&self) -> usize {
        self.toks.get(self.pos).map_or(self.end, |(o, _)| *o)
    }
    fn eat(&mut self, op: char) -> bool {
        if self.peek() == Some(&Tok::Op(op)) {
            self.pos += 1;
            true
        } else {
            false
        }
    }
    fn err<T>(&self, message: impl Into<String>) -> Result<T, ParseError> {
        Err(ParseError { offset: self.offset(), message: message.into() })
    }
    fn expr(&mut self) -> Result<Expr, ParseError> {
        let mut lhs = self.term()?;
        loop {
            if self.eat('+') {
                lhs = Expr::Add(Box::new(lhs), Box::new(self.term()?));
            } else if self.eat('-') {
                lhs = Expr::Sub(Box::new(lhs), Box::new(self.term()?));
            } else {
                return Ok(lhs);
            }
        }
    }
    fn term(&mut self) -> Result<Expr, ParseError> {
        let mut lhs = self.unary()?;
        loop {
            if self.eat('*') {
                lhs = Expr::Mul(Box::new(lhs), Box::new(self.unary()?));
            } else if self.eat('/') {
                lhs = Expr::Div(Box::new(lhs), Box::new(self.unary()?));
            } else {
                return Ok(lhs);
            }
        }
    }
    fn unary(&mut self) -> Result<Expr, ParseError> {
        if self.eat('-') {
            Ok(Expr::Neg(Box::new(self.unary()?)))
        } else if self.eat('+') {
            self.unary()
        } else {
            self.power()
        }
    }
    fn power(&mut self) -> Result<Expr, ParseError> {
        let base = self.atom()?;
        if self.eat('^') {
            Ok(Expr::Pow(Box::new(base), Box::new(self.unary()?)))
        } else {
            Ok(base)
        }
    }
    fn atom(&mut self) -> Result<Expr, ParseError> {
        match self.peek().cloned() {
            Some(Tok::Num(v)) => {
                self.pos += 1;
                Ok(Expr::Num(v))
            }
            Some(Tok::Ident(name)) => {
                self.pos += 1;
                let func = match name.as_str() {
                    "sqrt" => Some(Func::Sqrt),
                    "sin" => Some(Func::Sin),
                    "cos" => Some(Func::Cos),
                    _ => None,
                };
                if let Some(func) = func {
                    if !self.eat('(') {
                        return self.err(format!("`{name}` must be followed by `(`"));
                    }
                    let arg = self.expr()?;
                    if !self.eat(')') {
                        return self.err("expected `)`");
                    }
                    Ok(Expr::Call(func, Box::new(arg)))
                } else if self.peek() == Some(&Tok::Op('(')) {
                    self.err(format!("unknown function `{name}` (known: sqrt, sin, cos)"))
                } else if name == "pi" {
                    Ok(Expr::Pi)
                } else {
                    Ok(Expr::Name(name))
                }
            }
            Some(Tok::Op('(')) => {
                self.pos += 1;
                let e = self.expr()?;
                if !self.eat(')') {
                    return self.err("expected `)`");
                }
                Ok(e)
            }
            Some(Tok::Op(c)) => self.err(format!("unexpected `{c}`")),
            None => self.err("unexpected end of expression"),
        }
    }
}

impl Expr {
    /// Parses an expression of the spec language.
    pub fn parse(src: &str) -> Result<Expr, ParseError> {
        let toks = tokenize(src)?;
        if toks.is_empty() {
            return Err(ParseError { offset: 0, message: "empty expression".into() });
        }
        let mut p = Parser { toks, pos: 0, end: src.len() };
        let e = p.expr()?;
        if p.pos != p.toks.len() {
            return p.err("unexpected trailing input");
        }
        Ok(e)
    }

    /// Every name the expression refers to.
    pub fn names(&self) -> BTreeSet<String> {
        let mut set = BTreeSet::new();
        self.visit_names(&mut |n| {
            set.insert(n.to_string());
        });
        set
    }

    fn visit_names(&self, f: &mut dyn FnMut(&str)) {
        match self {
            Expr::Num(_) | Expr::Pi => {}
            Expr::Name(n) => f(n),
            Expr::Neg(a) | Expr::Call(_, a) => a.visit_names(f),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) | Expr::Pow(a, b) => {
                a.visit_names(f);
                b.visit_names(f);
            }
        }
    }

    /// Evaluates the expression, looking names up with `lookup`.
    pub fn eval(&self, lookup: &dyn Fn(&str) -> f64) -> f64 {
        match self {
            Expr::Num(v) => *v,
            Expr::Pi => std::f64::consts::PI,
            Expr::Name(n) => lookup(n),
            Expr::Neg(a) => -a.eval(lookup),
            Expr::Add(a, b) => a.eval(lookup) + b.eval(lookup),
            Expr::Sub(a, b) => a.eval(lookup) - b.eval(lookup),
            Expr::Mul(a, b) => a.eval(lookup) * b.eval(lookup),
            Expr::Div(a, b) => a.eval(lookup) / b.eval(lookup),
            Expr::Pow(a, b) => {
                let e = b.eval(lookup);
                if e.fract() == 0.0 && e.abs() < 64.0 {
                    a.eval(lookup).powi(e as i32)
                } else {
                    a.eval(lookup).powf(e)
                }
            }
            Expr::Call(Func::Sqrt, a) => a.eval(lookup).sqrt(),
            Expr::Call(Func::Sin, a) => a.eval(lookup).sin(),
            Expr::Call(Func::Cos, a) => a.eval(lookup).cos(),
        }
    }

    /// The value of a constant expression (no names), if it is one.
    pub fn constant(&self) -> Option<f64> {
        if self.names().is_empty() {
            Some(self.eval(&|_| f64::NAN))
        } else {
            None
        }
    }

    /// Prints the expression as Rust source, with `name(n)` giving the Rust
    /// text for a name.
    pub fn to_rust(&self, name: &dyn Fn(&str) -> String) -> String {
        match self {
            Expr::Num(v) => format!("{v:?}_f64"),
            Expr::Pi => "::core::f64::consts::PI".into(),
            Expr::Name(n) => name(n),
            Expr::Neg(a) => format!("(-{})", a.to_rust(name)),
            Expr::Add(a, b) => format!("({} + {})", a.to_rust(name), b.to_rust(name)),
            Expr::Sub(a, b) => format!("({} - {})", a.to_rust(name), b.to_rust(name)),
            Expr::Mul(a, b) => format!("({} * {})", a.to_rust(name), b.to_rust(name)),
            Expr::Div(a, b) => format!("({} / {})", a.to_rust(name), b.to_rust(name)),
            Expr::Pow(a, b) => match b.constant() {
                Some(e) if e.fract() == 0.0 && e.abs() < 64.0 => {
                    format!("{}.powi({})", a.to_rust(name), e as i32)
                }
                _ => format!("{}.powf({})", a.to_rust(name), b.to_rust(name)),
            },
            Expr::Call(f, a) => format!("{}.{}()", a.to_rust(name), f.name()),
        }
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.to_rust(&|n| n.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(s: &str) -> f64 {
        Expr::parse(s).unwrap().eval(&|n| match n {
            "a" => 2.0,
            "b" => 3.0,
            _ => panic!("{n}"),
        })
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(ev("1 + 2 * 3"), 7.0);
        assert_eq!(ev("(1 + 2) * 3"), 9.0);
        assert_eq!(ev("2 ^ 3 ^ 2"), 512.0);
        assert_eq!(ev("-a ^ 2"), -4.0);
        assert_eq!(ev("a - b - 1"), -2.0);
        assert_eq!(ev("12 / a / b"), 2.0);
        assert_eq!(ev("1.5e1 + 2E-1"), 15.2);
        assert!((ev("2*pi/a") - std::f64::consts::PI).abs() < 1e-15);
        assert!((ev("sqrt(a*8)") - 4.0).abs() < 1e-15);
        assert!((ev("sin(pi/2) + cos(0)") - 2.0).abs() < 1e-15);
    }

    #[test]
    fn errors_point_at_the_fault() {
        let e = Expr::parse("a + * b").unwrap_err();
        assert_eq!(e.offset, 4);
        let e = Expr::parse("tan(a)").unwrap_err();
        assert!(e.message.contains("unknown function `tan`"), "{e}");
        assert!(Expr::parse("(a + b").unwrap_err().message.contains("`)`"));
        assert!(Expr::parse("a $ b").unwrap_err().message.contains("`$`"));
        assert!(Expr::parse("").is_err());
        assert!(Expr::parse("a b").unwrap_err().message.contains("trailing"));
    }

    #[test]
    fn names_are_collected() {
        let e = Expr::parse("n_lower*MARN + MassA1top*sin(theta2)").unwrap();
        let names: Vec<_> = e.names().into_iter().collect();
        assert_eq!(names, ["MARN", "MassA1top", "n_lower", "theta2"]);
    }
}
