//! The crane's geometry as the replay viewer draws it: the spec's frames (parent, offset,
//! axis, coordinate), named points and links, read from the spec file the kinematics was
//! generated from ([`crate::spec::CraneSpec::source`]) and evaluated with a model's
//! parameter values, so the page's forward kinematics is the spec's with every override
//! applied. The offsets and points are numbers, parameters, or `+ - * /` of them with
//! parentheses (what a geometry needs); anything else is an error naming the spec element.

use serde::{Deserialize, Serialize};

/// A frame of the chain: the translation by `offset` in its parent, then the rotation
/// about `axis` by coordinate `coordinate` (or by the fixed `angle`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// Its name.
    pub name: String,
    /// Its parent (`world` for the root).
    pub parent: String,
    /// The origin in the parent's frame \[m\].
    pub offset: [f64; 3],
    /// `x`, `y` or `z`, of the parent's frame after the offset.
    pub axis: String,
    /// The index of its coordinate in q, if a coordinate turns it.
    pub coordinate: Option<usize>,
    /// Its fixed angle \[rad\] where no coordinate turns it.
    pub angle: f64,
}

/// A named point of the spec, fixed in a frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    /// Its name.
    pub name: String,
    /// Its frame.
    pub frame: String,
    /// Where in the frame \[m\].
    pub at: [f64; 3],
}

/// A link (an actuator) between two points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Link {
    /// Its name.
    pub name: String,
    /// Its base pin.
    pub from: String,
    /// Its top pin.
    pub to: String,
    /// Its stroke `[min, max]`, pin to pin \[m\].
    pub stroke: [f64; 2],
}

/// What the viewer needs of the crane's shape.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Geometry {
    /// The coordinates' names, in q's order.
    pub coordinates: Vec<String>,
    /// The frames, each after its parent.
    pub frames: Vec<Frame>,
    /// The named points.
    pub points: Vec<Point>,
    /// The links.
    pub links: Vec<Link>,
    /// The tip's point.
    pub tip: String,
    /// A length for the view: the sum of the frames' and the tip's offsets \[m\].
    pub reach: f64,
}

#[derive(Deserialize)]
struct SpecFile {
    #[serde(default)]
    coordinate: Vec<Named>,
    #[serde(default)]
    frame: Vec<FileFrame>,
    #[serde(default)]
    point: Vec<FilePoint>,
    #[serde(default)]
    link: Vec<FileLink>,
}

#[derive(Deserialize)]
struct Named {
    name: String,
}

#[derive(Deserialize)]
struct FileFrame {
    name: String,
    parent: String,
    #[serde(default)]
    offset: Option<[toml::Value; 3]>,
    axis: String,
    angle: toml::Value,
}

#[derive(Deserialize)]
struct FilePoint {
    name: String,
    frame: String,
    at: [toml::Value; 3],
}

#[derive(Deserialize)]
struct FileLink {
    name: String,
    from: String,
    to: String,
    stroke: [toml::Value; 2],
}

/// The geometry of spec text `source` with the parameter values `value(name)`.
pub fn geometry(source: &str, value: &dyn Fn(&str) -> Option<f64>) -> Result<Geometry, String> {
    let spec: SpecFile = toml::from_str(source).map_err(|e| format!("the spec file: {e}"))?;
    let coordinates: Vec<String> = spec.coordinate.iter().map(|c| c.name.clone()).collect();
    let eval = |v: &toml::Value, what: &str| -> Result<f64, String> {
        match v {
            toml::Value::Integer(i) => Ok(*i as f64),
            toml::Value::Float(f) => Ok(*f),
            toml::Value::String(s) => evaluate(s, value).map_err(|why| format!("{what} `{s}`: {why}")),
            other => Err(format!("{what}: {other} is not a number or an expression")),
        }
    };
    let three = |v: &[toml::Value; 3], what: &str| -> Result<[f64; 3], String> {
        Ok([eval(&v[0], what)?, eval(&v[1], what)?, eval(&v[2], what)?])
    };
    let mut frames = Vec::new();
    for f in &spec.frame {
        let what = format!("frame {}", f.name);
        if !["x", "y", "z"].contains(&f.axis.as_str()) {
            return Err(format!("{what}: axis `{}` is not x, y or z", f.axis));
        }
        let offset = match &f.offset {
            Some(o) => three(o, &format!("{what}'s offset"))?,
            None => [0.0; 3],
        };
        let coordinate = f.angle.as_str().and_then(|a| coordinates.iter().position(|c| c == a));
        let angle = if coordinate.is_some() { 0.0 } else { eval(&f.angle, &format!("{what}'s angle"))? };
        frames.push(Frame {
            name: f.name.clone(),
            parent: f.parent.clone(),
            offset,
            axis: f.axis.clone(),
            coordinate,
            angle,
        });
    }
    let points = spec
        .point
        .iter()
        .map(|p| {
            Ok(Point { name: p.name.clone(), frame: p.frame.clone(), at: three(&p.at, &format!("point {}", p.name))? })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let links = spec
        .link
        .iter()
        .map(|l| {
            let what = format!("link {}'s stroke", l.name);
            Ok(Link {
                name: l.name.clone(),
                from: l.from.clone(),
                to: l.to.clone(),
                stroke: [eval(&l.stroke[0], &what)?, eval(&l.stroke[1], &what)?],
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let tip = "tip".to_string();
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let tip_at = points.iter().find(|p| p.name == tip).map_or(0.0, |p| norm(p.at));
    let reach = frames.iter().map(|f| norm(f.offset)).sum::<f64>() + tip_at;
    Ok(Geometry { coordinates, frames, points, links, tip, reach: reach.max(0.1) })
}

/// The value of `text`: numbers, parameter names (`value`), unary minus, `+ - * /` and
/// parentheses.
pub fn evaluate(text: &str, value: &dyn Fn(&str) -> Option<f64>) -> Result<f64, String> {
    let tokens = tokens(text)?;
    let mut at = 0;
    let v = sum(&tokens, &mut at, value)?;
    if at != tokens.len() {
        return Err(format!("unexpected `{}`", tokens[at].text()));
    }
    Ok(v)
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Op(char),
}

impl Token {
    fn text(&self) -> String {
        match self {
            Token::Number(n) => n.to_string(),
            Token::Name(n) => n.clone(),
            Token::Op(c) => c.to_string(),
        }
    }
}

fn tokens(text: &str) -> Result<Vec<Token>, String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if "+-*/()".contains(c) {
            out.push(Token::Op(c));
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || ".eE".contains(chars[i])) {
                i += 1;
            }
            let s: String = chars[start..i].iter().collect();
            out.push(Token::Number(s.parse().map_err(|_| format!("`{s}` is not a number"))?));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push(Token::Name(chars[start..i].iter().collect()));
        } else {
            return Err(format!(
                "`{c}` is beyond what the viewer evaluates (numbers, parameters, + - * /, parentheses)"
            ));
        }
    }
    Ok(out)
}

fn sum(t: &[Token], at: &mut usize, value: &dyn Fn(&str) -> Option<f64>) -> Result<f64, String> {
    let mut v = product(t, at, value)?;
    while let Some(Token::Op(op @ ('+' | '-'))) = t.get(*at) {
        *at += 1;
        let rhs = product(t, at, value)?;
        v = if *op == '+' { v + rhs } else { v - rhs };
    }
    Ok(v)
}

fn product(t: &[Token], at: &mut usize, value: &dyn Fn(&str) -> Option<f64>) -> Result<f64, String> {
    let mut v = factor(t, at, value)?;
    while let Some(Token::Op(op @ ('*' | '/'))) = t.get(*at) {
        *at += 1;
        let rhs = factor(t, at, value)?;
        v = if *op == '*' { v * rhs } else { v / rhs };
    }
    Ok(v)
}

fn factor(t: &[Token], at: &mut usize, value: &dyn Fn(&str) -> Option<f64>) -> Result<f64, String> {
    let token = t.get(*at).ok_or("the expression ends early")?;
    *at += 1;
    match token {
        Token::Number(n) => Ok(*n),
        Token::Name(n) => {
            if t.get(*at) == Some(&Token::Op('(')) {
                return Err(format!("the function `{n}` is beyond what the viewer evaluates"));
            }
            value(n).ok_or_else(|| format!("`{n}` is not a parameter of the spec"))
        }
        Token::Op('-') => Ok(-factor(t, at, value)?),
        Token::Op('(') => {
            let v = sum(t, at, value)?;
            match t.get(*at) {
                Some(Token::Op(')')) => {
                    *at += 1;
                    Ok(v)
                }
                _ => Err("a `(` without its `)`".into()),
            }
        }
        Token::Op(c) => Err(format!("unexpected `{c}`")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions_of_numbers_and_parameters() {
        let value = |n: &str| match n {
            "u" => Some(0.28),
            "L1" => Some(2.954),
            _ => None,
        };
        assert_eq!(evaluate("-u", &value), Ok(-0.28));
        assert_eq!(evaluate("L1", &value), Ok(2.954));
        assert!((evaluate("2*(L1 - u)/4", &value).unwrap() - (2.954 - 0.28) / 2.0).abs() < 1e-15);
        assert!(evaluate("cos(u)", &value).unwrap_err().contains("function `cos`"));
        assert!(evaluate("v", &value).unwrap_err().contains("`v` is not a parameter"));
        assert!(evaluate("(u", &value).unwrap_err().contains("without its `)`"));
    }
}
