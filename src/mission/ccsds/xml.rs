//! NDM/XML (CCSDS 505.0-B) forms of the OEM and the AEM, read by translation into KVN.
//!
//! A file whose first non-blank character is `<` is NDM/XML. It is parsed with `quick-xml`
//! (well-formedness, matching end tags, entities) into a tree, and the tree is written out as
//! the equivalent KVN message, each KVN line placed on the line of the XML element it comes
//! from (a record on the line of its `EPOCH`; blank lines in between), so that the KVN reader ([`super::parse_oem`],
//! [`super::parse_aem`]) applies every rule of the KVN form and its errors and record lines
//! name the XML line. Where two KVN lines come from one XML line (a compact file), the later
//! ones are pushed down and a line map takes them back to the XML line. Element names are the
//! KVN keywords (the schemas' own names); namespace prefixes (`ndm:`) are dropped.
//!
//! Structure: `<oem id="CCSDS_OEM_VERS" version="2.0">` (or `<aem id="CCSDS_AEM_VERS" ...>`),
//! `<header>` (keywords), `<body>`, `<segment>`s of `<metadata>` (keywords) and `<data>`.
//! OEM data: `<COMMENT>`, `<stateVector>` (`EPOCH X Y Z X_DOT Y_DOT Z_DOT [X_DDOT Y_DDOT
//! Z_DDOT]`, km and km/s), `<covarianceMatrix>` (`EPOCH`, `COV_REF_FRAME`, the 21 elements
//! `CX_X .. CZ_DOT_Z_DOT` of the lower triangle). AEM data: `<attitudeState>`s holding one
//! element of the attitude type (`quaternionState`, `eulerAngle`, `spin`, ...): its `EPOCH`,
//! its `<quaternion>` `Q1 Q2 Q3 QC` (written in the order `QUATERNION_TYPE` says), its
//! `<rotationAngles>` / `<rotationRates>` `rotation1..3`, and the other numbers (rates, spin
//! and nutation elements) in document order. Units are attributes in XML and are not checked.
//! An AEM without `EULER_ROT_SEQ` whose `rotation1..3` carry `angle="X_ANGLE"` etc. (as in
//! the standard's annex G3) gets the sequence those attributes name.
//!
//! Refused with the line and the element: XML that is not well formed; another root (`<opm>`,
//! `<ndm>` combined messages) or a wrong `id`; an unexpected element; a number that is not
//! finite; a missing state-vector or covariance element; and KVN constructs inside XML (KVN
//! markers or `KEY = value` text, units in brackets `[km]` in a value), which the message says
//! are KVN-only. A `<COMMENT>` is free text: brackets in it are words of the comment.

use std::path::Path;

use quick_xml::events::Event;
use quick_xml::Reader;

use super::kvn::err;
use crate::mission::MissionError;

/// Whether `text` is NDM/XML (first non-blank character `<`, after a byte-order mark).
pub(crate) fn is_xml(text: &str) -> bool {
    text.strip_prefix('\u{feff}')
        .unwrap_or(text)
        .trim_start()
        .starts_with('<')
}

/// One element of the tree: local name, line of its start tag, line of its end tag,
/// attributes, text (concatenated) and children.
#[derive(Debug, Default)]
struct El {
    name: String,
    line: usize,
    end_line: usize,
    attrs: Vec<(String, String)>,
    text: String,
    /// Line of the first non-blank text.
    text_line: usize,
    kids: Vec<El>,
}

impl El {
    fn attr(&self, k: &str) -> Option<&str> {
        self.attrs.iter().find(|a| a.0 == k).map(|a| a.1.as_str())
    }
}

/// Byte offsets of line starts, to turn a position into a 1-based line.
struct Lines(Vec<usize>);

impl Lines {
    fn new(text: &str) -> Self {
        let mut v = vec![0];
        v.extend(
            text.bytes()
                .enumerate()
                .filter(|(_, b)| *b == b'\n')
                .map(|(i, _)| i + 1),
        );
        Self(v)
    }
    fn of(&self, pos: u64) -> usize {
        self.0.partition_point(|&s| s as u64 <= pos).max(1)
    }
}

fn local(name: &[u8]) -> String {
    let n = String::from_utf8_lossy(name);
    match n.rsplit_once(':') {
        Some((_, l)) => l.to_string(),
        None => n.into_owned(),
    }
}

fn tree(text: &str, path: &Path) -> Result<El, MissionError> {
    let lines = Lines::new(text);
    let mut r = Reader::from_str(text);
    let mut stack: Vec<El> = Vec::new();
    let mut root: Option<El> = None;
    let bad = |line: usize, what: &str, m: String| err(path, line, what, m);
    loop {
        let before = r.buffer_position();
        let ev = r.read_event().map_err(|e| {
            bad(
                lines.of(r.error_position()),
                "XML",
                format!("not well-formed NDM/XML: {e}"),
            )
        })?;
        let line = lines.of(before);
        let start = |b: &quick_xml::events::BytesStart| -> Result<El, MissionError> {
            let mut attrs = Vec::new();
            for a in b.attributes() {
                let a = a.map_err(|e| bad(line, "XML", format!("bad attribute: {e}")))?;
                let v = a
                    .unescape_value()
                    .map_err(|e| bad(line, "XML", format!("bad attribute value: {e}")))?;
                attrs.push((local(a.key.as_ref()), v.into_owned()));
            }
            Ok(El {
                name: local(b.name().as_ref()),
                line,
                end_line: line,
                attrs,
                ..El::default()
            })
        };
        let mut close = |el: El, stack: &mut Vec<El>| -> Result<(), MissionError> {
            match stack.last_mut() {
                Some(p) => p.kids.push(el),
                None if root.is_none() => root = Some(el),
                None => {
                    return Err(bad(
                        el.line,
                        &el.name,
                        "a second root element: one message per file".into(),
                    ))
                }
            }
            Ok(())
        };
        match ev {
            Event::Start(b) => stack.push(start(&b)?),
            Event::Empty(b) => {
                let el = start(&b)?;
                close(el, &mut stack)?;
            }
            Event::End(_) => {
                let mut el = stack
                    .pop()
                    .ok_or_else(|| bad(line, "XML", "end tag without a start".into()))?;
                el.end_line = lines.of(r.buffer_position());
                close(el, &mut stack)?;
            }
            Event::Text(t) => {
                let s = t.decode().map_err(|e| bad(line, "XML", format!("bad text: {e}")))?;
                match stack.last_mut() {
                    Some(top) => {
                        if top.text.trim().is_empty() && !s.trim().is_empty() {
                            let lead = &s[..s.len() - s.trim_start().len()];
                            top.text_line = line + lead.matches('\n').count();
                        }
                        top.text.push_str(&s)
                    }
                    None if s.trim().is_empty() => {}
                    None => return Err(kvn_outside(path, line, s.trim())),
                }
            }
            Event::CData(t) => {
                let s = String::from_utf8_lossy(&t).into_owned();
                if let Some(top) = stack.last_mut() {
                    top.text.push_str(&s);
                }
            }
            Event::GeneralRef(g) => {
                let c = match g.resolve_char_ref() {
                    Ok(Some(c)) => c,
                    _ => match &*g {
                        b"amp" => '&',
                        b"lt" => '<',
                        b"gt" => '>',
                        b"quot" => '"',
                        b"apos" => '\'',
                        other => {
                            return Err(bad(
                                line,
                                "XML",
                                format!("unknown entity &{};", String::from_utf8_lossy(other)),
                            ))
                        }
                    },
                };
                if let Some(top) = stack.last_mut() {
                    top.text.push(c);
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(bad(
            open.line,
            &open.name,
            format!("element <{}> is not closed", open.name),
        ));
    }
    root.ok_or_else(|| bad(1, "XML", "no root element".into()))
}

/// Text outside the root, or KVN text inside XML.
fn kvn_outside(path: &Path, line: usize, t: &str) -> MissionError {
    let word = t.split_whitespace().next().unwrap_or(t);
    err(
        path,
        line,
        word,
        format!(
            "KVN text `{}` in an NDM/XML file: a KVN-only construct (NDM/XML writes elements such as \
             <metadata> and <data> and <KEYWORD>value</KEYWORD>)",
            t.chars().take(40).collect::<String>()
        ),
    )
}

/// The KVN text being written, each line at (or after) the XML line it comes from.
struct Out {
    text: String,
    /// `map[k]`: XML line of KVN line `k + 1`.
    map: Vec<usize>,
}

impl Out {
    fn line(&mut self, xml_line: usize, s: &str) {
        while self.map.len() + 1 < xml_line {
            self.text.push('\n');
            self.map.push(self.map.len() + 1);
        }
        self.text.push_str(s);
        self.text.push('\n');
        self.map.push(xml_line);
    }
}

/// The text of a leaf, trimmed; KVN-only units in brackets are refused, except in a `COMMENT`,
/// which is free text (`<COMMENT>x y z [km]</COMMENT>` is a comment, as its KVN form is).
fn leaf<'a>(e: &'a El, path: &Path) -> Result<&'a str, MissionError> {
    let t = e.text.trim();
    if e.name == "COMMENT" {
        return Ok(t);
    }
    if t.ends_with(']') && t.contains('[') {
        return Err(err(
            path,
            e.line,
            &e.name,
            format!("`{t}`: a unit in brackets is KVN-only; NDM/XML gives units in a `units` attribute"),
        ));
    }
    if t.contains('\n') && e.name != "COMMENT" {
        return Err(err(path, e.line, &e.name, "a value on several lines"));
    }
    Ok(t)
}

/// A comment's text on one KVN line (an XML comment may span lines).
fn one_line(t: &str) -> String {
    t.replace(['\n', '\r'], " ")
}

/// A structural element must hold elements only (whitespace aside).
fn structural(e: &El, path: &Path) -> Result<(), MissionError> {
    let t = e.text.trim();
    if t.is_empty() {
        Ok(())
    } else {
        Err(kvn_outside(path, e.text_line.max(e.line), t))
    }
}

fn unexpected(e: &El, parent: &str, want: &str, path: &Path) -> MissionError {
    err(
        path,
        e.line,
        &e.name,
        format!("unexpected element <{}> in <{parent}> (expected {want})", e.name),
    )
}

/// Keyword elements of a header or metadata block as `KEY = value` lines.
fn keywords(block: &El, out: &mut Out, path: &Path) -> Result<(), MissionError> {
    structural(block, path)?;
    for k in &block.kids {
        if !k.kids.is_empty() {
            return Err(unexpected(&k.kids[0], &k.name, "a value", path));
        }
        let v = leaf(k, path)?;
        if k.name == "COMMENT" {
            out.line(k.line, &format!("COMMENT {}", one_line(v)));
        } else if v.is_empty() {
            // The KVN reader names the empty value.
            out.line(k.line, &format!("{} =", k.name));
        } else {
            out.line(k.line, &format!("{} = {v}", k.name));
        }
    }
    Ok(())
}

/// A number element: finite, or an error naming its line and element.
fn number<'a>(e: &'a El, path: &Path) -> Result<&'a str, MissionError> {
    let v = leaf(e, path)?;
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(v),
        _ => Err(MissionError::NotFinite {
            path: path.to_path_buf(),
            line: e.line,
            field: e.name.clone(),
            value: v.to_string(),
        }),
    }
}

const STATE: [&str; 9] = ["X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT", "X_DDOT", "Y_DDOT", "Z_DDOT"];
const COV: [&str; 6] = ["X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT"];

fn state_vector(sv: &El, out: &mut Out, path: &Path) -> Result<(), MissionError> {
    structural(sv, path)?;
    let mut epoch = None;
    let mut at = sv.line;
    let mut vals: [Option<&str>; 9] = [None; 9];
    for k in &sv.kids {
        if k.name == "EPOCH" {
            epoch = Some(leaf(k, path)?);
            at = k.line;
        } else if k.name == "COMMENT" {
        } else if let Some(i) = STATE.iter().position(|s| *s == k.name) {
            vals[i] = Some(number(k, path)?);
        } else {
            return Err(unexpected(
                k,
                "stateVector",
                "EPOCH, X .. Z_DOT, X_DDOT .. Z_DDOT",
                path,
            ));
        }
    }
    let epoch = epoch.ok_or_else(|| err(path, sv.line, "EPOCH", "<stateVector> without <EPOCH>"))?;
    let mut line = epoch.to_string();
    let n = if vals[6..].iter().any(Option::is_some) { 9 } else { 6 };
    for (i, v) in vals.iter().take(n).enumerate() {
        let v = v.ok_or_else(|| err(path, sv.line, STATE[i], format!("<stateVector> without <{}>", STATE[i])))?;
        line.push(' ');
        line.push_str(v);
    }
    out.line(at, &line);
    Ok(())
}

fn covariance(c: &El, out: &mut Out, path: &Path) -> Result<(), MissionError> {
    structural(c, path)?;
    let mut rows: Vec<Vec<Option<&str>>> = (0..6).map(|i| vec![None; i + 1]).collect();
    let mut first_value_line = c.line;
    for k in &c.kids {
        match k.name.as_str() {
            "COMMENT" => {}
            "EPOCH" | "COV_REF_FRAME" => out.line(k.line, &format!("{} = {}", k.name, leaf(k, path)?)),
            name => {
                let cell = name.strip_prefix('C').and_then(|rest| {
                    (0..6).find_map(|i| {
                        let r = rest.strip_prefix(COV[i])?.strip_prefix('_')?;
                        (0..=i).find(|&j| r == COV[j]).map(|j| (i, j))
                    })
                });
                let Some((i, j)) = cell else {
                    return Err(unexpected(
                        k,
                        "covarianceMatrix",
                        "EPOCH, COV_REF_FRAME, CX_X .. CZ_DOT_Z_DOT",
                        path,
                    ));
                };
                if first_value_line == c.line {
                    first_value_line = k.line;
                }
                rows[i][j] = Some(number(k, path)?);
            }
        }
    }
    for (i, row) in rows.iter().enumerate() {
        let mut s: Vec<&str> = Vec::new();
        for (j, v) in row.iter().enumerate() {
            let name = format!("C{}_{}", COV[i], COV[j]);
            s.push(v.ok_or_else(|| err(path, c.line, &name, format!("<covarianceMatrix> without <{name}>")))?);
        }
        out.line(first_value_line.max(c.line), &s.join(" "));
    }
    Ok(())
}

/// One `<attitudeState>` as a KVN data line (module doc); `scalar_first` from
/// `QUATERNION_TYPE`.
fn attitude_state(a: &El, scalar_first: bool, out: &mut Out, path: &Path) -> Result<(), MissionError> {
    structural(a, path)?;
    let [ty] = a.kids.as_slice() else {
        let at = a.kids.get(1).unwrap_or(a);
        return Err(err(
            path,
            at.line,
            &at.name,
            "an <attitudeState> holds exactly one element of the attitude type",
        ));
    };
    structural(ty, path)?;
    let mut epoch = None;
    let mut at = ty.line;
    let mut quat: [Option<&str>; 4] = [None; 4];
    let mut angles: [Option<&str>; 3] = [None; 3];
    let mut rest: Vec<&str> = Vec::new();
    for k in &ty.kids {
        match k.name.as_str() {
            "EPOCH" => {
                epoch = Some(leaf(k, path)?);
                at = k.line;
            }
            "COMMENT" => {}
            "quaternion" | "rotationAngles" => {
                structural(k, path)?;
                for q in &k.kids {
                    let slot = match (k.name.as_str(), q.name.as_str()) {
                        ("quaternion", "Q1") => quat.get_mut(0),
                        ("quaternion", "Q2") => quat.get_mut(1),
                        ("quaternion", "Q3") => quat.get_mut(2),
                        ("quaternion", "QC") => quat.get_mut(3),
                        ("rotationAngles", "rotation1") => angles.get_mut(0),
                        ("rotationAngles", "rotation2") => angles.get_mut(1),
                        ("rotationAngles", "rotation3") => angles.get_mut(2),
                        _ => None,
                    };
                    let Some(slot) = slot else {
                        return Err(unexpected(q, &k.name, "Q1 Q2 Q3 QC or rotation1..3", path));
                    };
                    *slot = Some(number(q, path)?);
                }
            }
            name if k.kids.is_empty() => {
                let known = ["SPIN_", "NUTATION", "MOMENTUM_"].iter().any(|p| name.starts_with(p))
                    || name.ends_with("_DOT")
                    || name.contains("ANGVEL")
                    || name.contains("RATE");
                if !known {
                    return Err(unexpected(k, &ty.name, "EPOCH, the attitude and its rates", path));
                }
                rest.push(number(k, path)?)
            }
            _ => {
                structural(k, path)?;
                for q in &k.kids {
                    if !q.kids.is_empty() {
                        return Err(unexpected(&q.kids[0], &q.name, "a number", path));
                    }
                    rest.push(number(q, path)?);
                }
            }
        }
    }
    let epoch = epoch.ok_or_else(|| err(path, ty.line, "EPOCH", format!("<{}> without <EPOCH>", ty.name)))?;
    let mut cols: Vec<&str> = Vec::new();
    if quat.iter().any(Option::is_some) {
        let names = ["Q1", "Q2", "Q3", "QC"];
        let mut q = Vec::new();
        for (i, v) in quat.iter().enumerate() {
            q.push(v.ok_or_else(|| err(path, ty.line, names[i], format!("<quaternion> without <{}>", names[i])))?);
        }
        if scalar_first {
            q.rotate_right(1);
        }
        cols.extend(q);
    }
    if angles.iter().any(Option::is_some) {
        for (i, v) in angles.iter().enumerate() {
            let name = format!("rotation{}", i + 1);
            cols.push(v.ok_or_else(|| err(path, ty.line, &name, format!("<rotationAngles> without <{name}>")))?);
        }
    }
    cols.extend(rest);
    out.line(at, &format!("{epoch} {}", cols.join(" ")));
    Ok(())
}

/// Translate an NDM/XML OEM or AEM (`kind` `"oem"` or `"aem"`) into KVN: the text and the map
/// from KVN lines to XML lines (module doc).
pub(crate) fn to_kvn(text: &str, kind: &str, path: &Path) -> Result<(String, Vec<usize>), MissionError> {
    let root = tree(text, path)?;
    let upper = kind.to_ascii_uppercase();
    if root.name != kind {
        return Err(err(
            path,
            root.line,
            &root.name,
            format!(
                "the root element is <{}>, expected <{kind}>: this file is not an NDM/XML {upper}{}",
                root.name,
                if root.name == "ndm" {
                    " (combined <ndm> instances are not read: give each message its own file)"
                } else {
                    ""
                }
            ),
        ));
    }
    let id = format!("CCSDS_{upper}_VERS");
    if root.attr("id") != Some(id.as_str()) {
        return Err(err(
            path,
            root.line,
            "id",
            format!("<{kind}> needs id=\"{id}\" (found {:?})", root.attr("id").unwrap_or("")),
        ));
    }
    let version = root.attr("version").ok_or_else(|| {
        err(
            path,
            root.line,
            "version",
            format!("<{kind}> without a version attribute"),
        )
    })?;
    structural(&root, path)?;
    let mut out = Out {
        text: String::new(),
        map: Vec::new(),
    };
    out.line(root.line, &format!("{id} = {version}"));
    let mut seen_header = false;
    for part in &root.kids {
        match (part.name.as_str(), seen_header) {
            ("header", false) => {
                keywords(part, &mut out, path)?;
                seen_header = true;
            }
            ("body", true) => {
                structural(part, path)?;
                for seg in &part.kids {
                    if seg.name != "segment" {
                        return Err(unexpected(seg, "body", "<segment>", path));
                    }
                    segment(seg, kind, &mut out, path)?;
                }
            }
            _ => return Err(unexpected(part, kind, "<header> then <body>", path)),
        }
    }
    Ok((out.text, out.map))
}

fn segment(seg: &El, kind: &str, out: &mut Out, path: &Path) -> Result<(), MissionError> {
    structural(seg, path)?;
    let (Some(meta), Some(data), true) = (seg.kids.first(), seg.kids.get(1), seg.kids.len() == 2) else {
        let at = seg.kids.get(2).unwrap_or(seg);
        return Err(err(path, at.line, &at.name, "a <segment> holds <metadata> then <data>"));
    };
    if meta.name != "metadata" {
        return Err(unexpected(meta, "segment", "<metadata>", path));
    }
    if data.name != "data" {
        return Err(unexpected(data, "segment", "<data>", path));
    }
    out.line(meta.line, "META_START");
    keywords(meta, out, path)?;
    if kind == "aem" && !meta.kids.iter().any(|k| k.name == "EULER_ROT_SEQ") {
        if let Some(seq) = rotation_sequence(data) {
            out.line(meta.end_line, &format!("EULER_ROT_SEQ = {seq}"));
        }
    }
    out.line(meta.end_line, "META_STOP");
    structural(data, path)?;
    if kind == "aem" {
        let scalar_first = meta
            .kids
            .iter()
            .find(|k| k.name == "QUATERNION_TYPE")
            .is_some_and(|k| k.text.trim().eq_ignore_ascii_case("FIRST"));
        out.line(data.line, "DATA_START");
        for a in &data.kids {
            match a.name.as_str() {
                "COMMENT" => out.line(a.line, &format!("COMMENT {}", one_line(leaf(a, path)?))),
                "attitudeState" => attitude_state(a, scalar_first, out, path)?,
                _ => return Err(unexpected(a, "data", "<COMMENT> or <attitudeState>", path)),
            }
        }
        out.line(data.end_line, "DATA_STOP");
    } else {
        let mut in_cov = false;
        for d in &data.kids {
            match (d.name.as_str(), in_cov) {
                ("COMMENT", _) => out.line(d.line, &format!("COMMENT {}", one_line(leaf(d, path)?))),
                ("stateVector", false) => state_vector(d, out, path)?,
                ("covarianceMatrix", _) => {
                    if !in_cov {
                        out.line(d.line, "COVARIANCE_START");
                        in_cov = true;
                    }
                    covariance(d, out, path)?;
                }
                _ => return Err(unexpected(d, "data", "<stateVector>s, then <covarianceMatrix>es", path)),
            }
        }
        if in_cov {
            out.line(data.end_line, "COVARIANCE_STOP");
        }
    }
    Ok(())
}

/// The rotation sequence the `angle` attributes of the first `<rotationAngles>` name
/// (`X_ANGLE`, `Y_ANGLE`, `Z_ANGLE`): NDM/XML may give the axes there instead of in
/// `EULER_ROT_SEQ` (annex G3 of 505.0-B).
fn rotation_sequence(data: &El) -> Option<String> {
    let angles = data
        .kids
        .iter()
        .filter(|a| a.name == "attitudeState")
        .flat_map(|a| &a.kids)
        .flat_map(|t| &t.kids)
        .find(|k| k.name == "rotationAngles")?;
    let mut seq = String::new();
    for n in ["rotation1", "rotation2", "rotation3"] {
        let r = angles.kids.iter().find(|k| k.name == n)?;
        let axis = r.attr("angle")?.strip_suffix("_ANGLE")?;
        if !matches!(axis, "X" | "Y" | "Z") {
            return None;
        }
        seq.push_str(axis);
    }
    Some(seq)
}

/// Take the line numbers of an error back to the XML file.
pub(crate) fn remap_error(e: MissionError, map: &[usize]) -> MissionError {
    let back = |l: usize| map.get(l.wrapping_sub(1)).copied().unwrap_or(l);
    match e {
        MissionError::Ccsds {
            path,
            line,
            field,
            message,
        } => MissionError::Ccsds {
            path,
            line: back(line),
            field,
            message,
        },
        MissionError::NotFinite {
            path,
            line,
            field,
            value,
        } => MissionError::NotFinite {
            path,
            line: back(line),
            field,
            value,
        },
        other => other,
    }
}

/// `l` (a KVN line of the translation) as the XML line.
pub(crate) fn back(map: &[usize], l: usize) -> usize {
    map.get(l.wrapping_sub(1)).copied().unwrap_or(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_kept_and_compact_files_mapped() {
        let x =
            "<oem id=\"CCSDS_OEM_VERS\" version=\"2.0\">\n<header>\n<CREATION_DATE>2025-001T00:00:00</CREATION_DATE>\n\
                 <ORIGINATOR>X</ORIGINATOR></header>\n<body/></oem>";
        let (k, map) = to_kvn(x, "oem", Path::new("f")).unwrap();
        let lines: Vec<&str> = k.lines().collect();
        assert_eq!(lines[0], "CCSDS_OEM_VERS = 2.0");
        assert_eq!(lines[2], "CREATION_DATE = 2025-001T00:00:00");
        // ORIGINATOR is on XML line 4, as is nothing else: kept there.
        assert_eq!((lines[3], map[3]), ("ORIGINATOR = X", 4));
        let e = to_kvn(
            "<oem id=\"CCSDS_OEM_VERS\" version=\"2.0\">\nMETA_START\n</oem>",
            "oem",
            Path::new("f"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("f:2: field `META_START`") && e.contains("KVN-only"), "{e}");
        let e = to_kvn(
            "<oem id=\"CCSDS_OEM_VERS\" version=\"2.0\">\n<header>\n</head></oem>",
            "oem",
            Path::new("f"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("not well-formed"), "{e}");
    }
}
