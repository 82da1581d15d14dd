//! The model schema of api.md as plain Rust data, and its parsing from a generic tree.
//!
//! Python dicts and TOML documents are both turned into [`Value`] first, so that one parser
//! reports every error with the same field path (`links[3].inertia[1][2]`).
use crate::error::{Error, Result};

/// A dynamically typed tree: what a Python dict or a TOML document holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    List(Vec<Value>),
    Map(Vec<(String, Value)>),
}

impl Value {
    fn kind(&self) -> &'static str {
        match self {
            Value::Null => "None",
            Value::Bool(_) => "a bool",
            Value::Int(_) => "an int",
            Value::Float(_) => "a float",
            Value::Str(_) => "a string",
            Value::List(_) => "a list",
            Value::Map(_) => "a mapping",
        }
    }
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Map(items) => items.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
}

impl From<toml::Value> for Value {
    fn from(v: toml::Value) -> Self {
        match v {
            toml::Value::String(s) => Value::Str(s),
            toml::Value::Integer(i) => Value::Int(i),
            toml::Value::Float(f) => Value::Float(f),
            toml::Value::Boolean(b) => Value::Bool(b),
            toml::Value::Datetime(d) => Value::Str(d.to_string()),
            toml::Value::Array(a) => Value::List(a.into_iter().map(Value::from).collect()),
            toml::Value::Table(t) => Value::Map(t.into_iter().map(|(k, v)| (k, Value::from(v))).collect()),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct JointSpec {
    pub axis: [f64; 3],
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    /// Symmetric motor torque limit `|tau_j| <= effort` (N m), as URDF's `<limit effort>`;
    /// None is unlimited.
    pub effort: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum DampingSpec {
    /// The Eelume slender-cylinder model of eelume.md.
    SlenderCylinder {
        radius: f64,
        length: f64,
        c_d1: f64,
        c_d4: f64,
        c_dc: f64,
        c_dl: f64,
        beta: f64,
        gamma: f64,
        segments: usize,
    },
    /// Fossen-style `diag(linear) nu + diag(quadratic) |nu| nu` at the link origin.
    Diagonal { linear: [f64; 6], quadratic: [f64; 6] },
}

#[derive(Clone, Debug, PartialEq)]
pub struct LinkSpec {
    pub name: String,
    pub parent: Option<String>,
    pub joint: Option<JointSpec>,
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia: [[f64; 3]; 3],
    pub volume: f64,
    pub cob: [f64; 3],
    pub added_mass: Option<[[f64; 6]; 6]>,
    pub damping: Option<DampingSpec>,
    /// Rigidly attached hydrodynamic bodies (api.md, `attached`): each a damping at its own
    /// frame, evaluated with that frame's own velocity. Empty for most links.
    pub attached: Vec<AttachedSpec>,
}

/// A body welded to a link, with its own damping at its own frame (`xyz`, `rpy` in the link).
#[derive(Clone, Debug, PartialEq)]
pub struct AttachedSpec {
    pub name: Option<String>,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub damping: DampingSpec,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FrameSpec {
    pub name: String,
    pub link: String,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterSpec {
    pub link: String,
    pub xyz: [f64; 3],
    pub direction: [f64; 3],
    /// Thrust limits `f_min <= u <= f_max` (N); None is unlimited on that side.
    pub f_min: Option<f64>,
    pub f_max: Option<f64>,
    /// First-order lag `T u_dot = u_command - u` (s); None (or 0) is no lag.
    pub time_constant: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ModelSpec {
    pub gravity: [f64; 3],
    pub fluid_density: f64,
    pub links: Vec<LinkSpec>,
    pub frames: Vec<FrameSpec>,
    pub thrusters: Vec<ThrusterSpec>,
}

// ---------------------------------------------------------------- parsing helpers

fn num(v: &Value, path: &str) -> Result<f64> {
    let x = match v {
        Value::Float(f) => *f,
        Value::Int(i) => *i as f64,
        other => return Err(Error::model(path, format!("expected a number, got {}", other.kind()))),
    };
    if !x.is_finite() {
        return Err(Error::model(path, format!("must be finite, got {x}")));
    }
    Ok(x)
}

fn list<'a>(v: &'a Value, path: &str) -> Result<&'a [Value]> {
    match v {
        Value::List(items) => Ok(items),
        other => Err(Error::model(path, format!("expected a list, got {}", other.kind()))),
    }
}

fn vec_n<const N: usize>(v: &Value, path: &str) -> Result<[f64; N]> {
    let items = list(v, path)?;
    if items.len() != N {
        return Err(Error::model(path, format!("expected {N} numbers, got {}", items.len())));
    }
    let mut out = [0.0; N];
    for (i, item) in items.iter().enumerate() {
        out[i] = num(item, &format!("{path}[{i}]"))?;
    }
    Ok(out)
}

fn mat_n<const N: usize>(v: &Value, path: &str) -> Result<[[f64; N]; N]> {
    let rows = list(v, path)?;
    if rows.len() != N {
        return Err(Error::model(path, format!("expected a {N}x{N} matrix, got {} rows", rows.len())));
    }
    let mut out = [[0.0; N]; N];
    for (i, row) in rows.iter().enumerate() {
        out[i] = vec_n::<N>(row, &format!("{path}[{i}]"))?;
    }
    Ok(out)
}

fn string(v: &Value, path: &str) -> Result<String> {
    match v {
        Value::Str(s) => Ok(s.clone()),
        other => Err(Error::model(path, format!("expected a string, got {}", other.kind()))),
    }
}

fn map<'a>(v: &'a Value, path: &str, allowed: &[&str]) -> Result<&'a [(String, Value)]> {
    match v {
        Value::Map(items) => {
            for (k, _) in items {
                if !allowed.contains(&k.as_str()) {
                    // A key that would not read as one path component is quoted: empty, or
                    // with whitespace, a control character (escaped) or a path character.
                    let odd = k.is_empty()
                        || k.contains(|c: char| c.is_whitespace() || c.is_control() || ".[]:\"".contains(c));
                    let key = if odd { format!("{k:?}") } else { k.clone() };
                    return Err(Error::model(
                        format!("{path}.{key}"),
                        format!("unknown field (expected one of: {})", allowed.join(", ")),
                    ));
                }
            }
            Ok(items)
        }
        other => Err(Error::model(path, format!("expected a mapping, got {}", other.kind()))),
    }
}

/// A present, non-None field.
fn field<'a>(v: &'a Value, key: &str) -> Option<&'a Value> {
    match v.get(key) {
        None | Some(Value::Null) => None,
        Some(x) => Some(x),
    }
}

fn required<'a>(v: &'a Value, key: &str, path: &str) -> Result<&'a Value> {
    field(v, key).ok_or_else(|| Error::model(join_path(path, key), "missing required field"))
}

fn join_path(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

// ---------------------------------------------------------------- the schema

impl ModelSpec {
    /// Parse the api.md schema. Checks types and shapes; physical validity is checked by
    /// [`crate::Model::new`].
    pub fn from_value(v: &Value) -> Result<ModelSpec> {
        map(v, "model", &["gravity", "fluid_density", "links", "frames", "thrusters"])?;
        let gravity = match field(v, "gravity") {
            Some(g) => vec_n::<3>(g, "gravity")?,
            None => [0.0, 0.0, 9.81],
        };
        let fluid_density = match field(v, "fluid_density") {
            Some(x) => num(x, "fluid_density")?,
            None => 1000.0,
        };
        let links_v = list(required(v, "links", "")?, "links")?;
        let mut links = Vec::with_capacity(links_v.len());
        for (i, l) in links_v.iter().enumerate() {
            links.push(parse_link(l, &format!("links[{i}]"))?);
        }
        let mut frames = Vec::new();
        if let Some(fv) = field(v, "frames") {
            for (i, f) in list(fv, "frames")?.iter().enumerate() {
                let p = format!("frames[{i}]");
                map(f, &p, &["name", "link", "xyz", "rpy"])?;
                frames.push(FrameSpec {
                    name: string(required(f, "name", &p)?, &join_path(&p, "name"))?,
                    link: string(required(f, "link", &p)?, &join_path(&p, "link"))?,
                    xyz: opt_vec3(f, "xyz", &p)?,
                    rpy: opt_vec3(f, "rpy", &p)?,
                });
            }
        }
        let mut thrusters = Vec::new();
        if let Some(tv) = field(v, "thrusters") {
            for (i, t) in list(tv, "thrusters")?.iter().enumerate() {
                let p = format!("thrusters[{i}]");
                map(t, &p, &["link", "xyz", "direction", "name", "f_min", "f_max", "time_constant"])?;
                // An optional label, unused by the dynamics, but it must be a string.
                if let Some(n) = field(t, "name") {
                    string(n, &join_path(&p, "name"))?;
                }
                thrusters.push(ThrusterSpec {
                    link: string(required(t, "link", &p)?, &join_path(&p, "link"))?,
                    xyz: opt_vec3(t, "xyz", &p)?,
                    direction: vec_n::<3>(required(t, "direction", &p)?, &join_path(&p, "direction"))?,
                    f_min: opt_num(t, "f_min", &p)?,
                    f_max: opt_num(t, "f_max", &p)?,
                    time_constant: opt_num(t, "time_constant", &p)?,
                });
            }
        }
        Ok(ModelSpec { gravity, fluid_density, links, frames, thrusters })
    }

    /// The schema dict of api.md; round-trips through [`ModelSpec::from_value`].
    pub fn to_value(&self) -> Value {
        let v3 = |a: &[f64; 3]| Value::List(a.iter().map(|x| Value::Float(*x)).collect());
        let v6 = |a: &[f64; 6]| Value::List(a.iter().map(|x| Value::Float(*x)).collect());
        let m = |k: &str, v: Value| (k.to_string(), v);
        let links = self
            .links
            .iter()
            .map(|l| {
                let mut items = vec![
                    m("name", Value::Str(l.name.clone())),
                    m("parent", l.parent.clone().map(Value::Str).unwrap_or(Value::Null)),
                    m(
                        "joint",
                        match &l.joint {
                            None => Value::Null,
                            Some(j) => {
                                let mut items =
                                    vec![m("axis", v3(&j.axis)), m("xyz", v3(&j.xyz)), m("rpy", v3(&j.rpy))];
                                if let Some(e) = j.effort {
                                    items.push(m("effort", Value::Float(e)));
                                }
                                Value::Map(items)
                            }
                        },
                    ),
                    m("mass", Value::Float(l.mass)),
                    m("com", v3(&l.com)),
                    m("inertia", Value::List(l.inertia.iter().map(v3).collect())),
                    m("volume", Value::Float(l.volume)),
                    m("cob", v3(&l.cob)),
                ];
                if let Some(a) = &l.added_mass {
                    items.push(m("added_mass", Value::List(a.iter().map(v6).collect())));
                }
                if let Some(d) = &l.damping {
                    let dv = damping_value(d);
                    items.push(m("damping", dv));
                }
                if !l.attached.is_empty() {
                    let list = l
                        .attached
                        .iter()
                        .map(|a| {
                            let mut e = Vec::new();
                            if let Some(n) = &a.name {
                                e.push(m("name", Value::Str(n.clone())));
                            }
                            e.push(m("xyz", v3(&a.xyz)));
                            e.push(m("rpy", v3(&a.rpy)));
                            e.push(m("damping", damping_value(&a.damping)));
                            Value::Map(e)
                        })
                        .collect();
                    items.push(m("attached", Value::List(list)));
                }
                Value::Map(items)
            })
            .collect();
        let frames = self
            .frames
            .iter()
            .map(|f| {
                Value::Map(vec![
                    m("name", Value::Str(f.name.clone())),
                    m("link", Value::Str(f.link.clone())),
                    m("xyz", v3(&f.xyz)),
                    m("rpy", v3(&f.rpy)),
                ])
            })
            .collect();
        let thrusters = self
            .thrusters
            .iter()
            .map(|t| {
                let mut items = vec![
                    m("link", Value::Str(t.link.clone())),
                    m("xyz", v3(&t.xyz)),
                    m("direction", v3(&t.direction)),
                ];
                for (k, x) in [("f_min", t.f_min), ("f_max", t.f_max), ("time_constant", t.time_constant)] {
                    if let Some(x) = x {
                        items.push(m(k, Value::Float(x)));
                    }
                }
                Value::Map(items)
            })
            .collect();
        Value::Map(vec![
            m("gravity", v3(&self.gravity)),
            m("fluid_density", Value::Float(self.fluid_density)),
            m("links", Value::List(links)),
            m("frames", Value::List(frames)),
            m("thrusters", Value::List(thrusters)),
        ])
    }

    /// Parse a TOML document with the same structure (a missing `parent`/`joint` is None).
    pub fn from_toml_str(text: &str) -> Result<ModelSpec> {
        let v: toml::Value =
            toml::from_str(text).map_err(|e| Error::model("toml", e.to_string().trim().to_string()))?;
        ModelSpec::from_value(&Value::from(v))
    }
}

fn opt_num(v: &Value, key: &str, path: &str) -> Result<Option<f64>> {
    match field(v, key) {
        Some(x) => Ok(Some(num(x, &join_path(path, key))?)),
        None => Ok(None),
    }
}

fn opt_vec3(v: &Value, key: &str, path: &str) -> Result<[f64; 3]> {
    match field(v, key) {
        Some(x) => vec_n::<3>(x, &join_path(path, key)),
        None => Ok([0.0; 3]),
    }
}

fn damping_value(d: &DampingSpec) -> Value {
    let m = |k: &str, v: Value| (k.to_string(), v);
    let v6 = |a: &[f64; 6]| Value::List(a.iter().map(|x| Value::Float(*x)).collect());
    match d {
        DampingSpec::SlenderCylinder { radius, length, c_d1, c_d4, c_dc, c_dl, beta, gamma, segments } => {
            Value::Map(vec![
                m("kind", Value::Str("slender_cylinder".into())),
                m("radius", Value::Float(*radius)),
                m("length", Value::Float(*length)),
                m("C_d1", Value::Float(*c_d1)),
                m("C_d4", Value::Float(*c_d4)),
                m("C_dC", Value::Float(*c_dc)),
                m("C_dL", Value::Float(*c_dl)),
                m("beta", Value::Float(*beta)),
                m("gamma", Value::Float(*gamma)),
                m("segments", Value::Int(*segments as i64)),
            ])
        }
        DampingSpec::Diagonal { linear, quadratic } => Value::Map(vec![
            m("kind", Value::Str("diagonal".into())),
            m("linear", v6(linear)),
            m("quadratic", v6(quadratic)),
        ]),
    }
}

fn parse_link(l: &Value, p: &str) -> Result<LinkSpec> {
    map(
        l,
        p,
        &[
            "name",
            "parent",
            "joint",
            "mass",
            "com",
            "inertia",
            "volume",
            "cob",
            "added_mass",
            "damping",
            "attached",
        ],
    )?;
    let name = string(required(l, "name", p)?, &join_path(p, "name"))?;
    let parent = match field(l, "parent") {
        Some(x) => Some(string(x, &join_path(p, "parent"))?),
        None => None,
    };
    let joint = match field(l, "joint") {
        Some(j) => {
            let jp = join_path(p, "joint");
            map(j, &jp, &["axis", "xyz", "rpy", "effort"])?;
            Some(JointSpec {
                axis: vec_n::<3>(required(j, "axis", &jp)?, &join_path(&jp, "axis"))?,
                xyz: opt_vec3(j, "xyz", &jp)?,
                rpy: opt_vec3(j, "rpy", &jp)?,
                effort: opt_num(j, "effort", &jp)?,
            })
        }
        None => None,
    };
    let mass = num(required(l, "mass", p)?, &join_path(p, "mass"))?;
    let com = vec_n::<3>(required(l, "com", p)?, &join_path(p, "com"))?;
    let inertia = mat_n::<3>(required(l, "inertia", p)?, &join_path(p, "inertia"))?;
    let volume = match field(l, "volume") {
        Some(x) => num(x, &join_path(p, "volume"))?,
        None => 0.0,
    };
    let cob = match field(l, "cob") {
        Some(x) => vec_n::<3>(x, &join_path(p, "cob"))?,
        None => [0.0; 3],
    };
    let added_mass = match field(l, "added_mass") {
        Some(x) => Some(mat_n::<6>(x, &join_path(p, "added_mass"))?),
        None => None,
    };
    let damping = match field(l, "damping") {
        Some(d) => Some(parse_damping(d, &join_path(p, "damping"))?),
        None => None,
    };
    let mut attached = Vec::new();
    if let Some(a) = field(l, "attached") {
        let ap = join_path(p, "attached");
        let Value::List(items) = a else {
            return Err(Error::model(ap, "expected a list of {xyz, rpy, damping} tables"));
        };
        for (k, item) in items.iter().enumerate() {
            let ip = format!("{ap}[{k}]");
            map(item, &ip, &["name", "xyz", "rpy", "damping"])?;
            let name = match field(item, "name") {
                Some(x) => Some(string(x, &join_path(&ip, "name"))?),
                None => None,
            };
            attached.push(AttachedSpec {
                name,
                xyz: opt_vec3(item, "xyz", &ip)?,
                rpy: opt_vec3(item, "rpy", &ip)?,
                damping: parse_damping(required(item, "damping", &ip)?, &join_path(&ip, "damping"))?,
            });
        }
    }
    Ok(LinkSpec { name, parent, joint, mass, com, inertia, volume, cob, added_mass, damping, attached })
}

fn parse_damping(d: &Value, p: &str) -> Result<DampingSpec> {
    let kind = string(required(d, "kind", p)?, &join_path(p, "kind"))?;
    match kind.as_str() {
        "slender_cylinder" => {
            map(
                d,
                p,
                &["kind", "radius", "length", "C_d1", "C_d4", "C_dC", "C_dL", "beta", "gamma", "segments"],
            )?;
            let g = |k: &str| -> Result<f64> { num(required(d, k, p)?, &join_path(p, k)) };
            let segments = match field(d, "segments") {
                None => 10,
                Some(Value::Int(i)) if *i >= 1 && *i <= 10_000 => *i as usize,
                Some(other) => {
                    return Err(Error::model(
                        join_path(p, "segments"),
                        format!("expected an integer in 1..=10000, got {other:?}"),
                    ))
                }
            };
            Ok(DampingSpec::SlenderCylinder {
                radius: g("radius")?,
                length: g("length")?,
                c_d1: g("C_d1")?,
                c_d4: g("C_d4")?,
                c_dc: g("C_dC")?,
                c_dl: g("C_dL")?,
                beta: g("beta")?,
                gamma: g("gamma")?,
                segments,
            })
        }
        "diagonal" => {
            map(d, p, &["kind", "linear", "quadratic"])?;
            let linear = match field(d, "linear") {
                Some(x) => vec_n::<6>(x, &join_path(p, "linear"))?,
                None => [0.0; 6],
            };
            let quadratic = match field(d, "quadratic") {
                Some(x) => vec_n::<6>(x, &join_path(p, "quadratic"))?,
                None => [0.0; 6],
            };
            Ok(DampingSpec::Diagonal { linear, quadratic })
        }
        other => Err(Error::model(
            join_path(p, "kind"),
            format!("unknown damping kind '{other}' (expected 'slender_cylinder' or 'diagonal')"),
        )),
    }
}
