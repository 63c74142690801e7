//! The XML layer of the URDF reader: roxmltree under zfd's limits, its
//! errors with lines, undeclared namespace prefixes, the nesting check.

use roxmltree::ParsingOptions;

use super::{MAX_URDF_DEPTH, MAX_URDF_NODES};
pub(crate) use crate::error::{cut, short};
use crate::error::{ModelError, Result};

/// Byte offset to 1-based line: the offsets of every newline, found once.
pub(crate) struct Lines(Vec<usize>);

impl Lines {
    pub(crate) fn new(text: &str) -> Self {
        Self(
            text.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
        )
    }

    /// The line of byte `pos`.
    pub(crate) fn line(&self, pos: usize) -> u32 {
        let n = self.0.partition_point(|&nl| nl < pos);
        u32::try_from(n + 1).unwrap_or(u32::MAX)
    }
}

pub(super) fn parse_raw(
    text: &str,
) -> core::result::Result<roxmltree::Document<'_>, roxmltree::Error> {
    let opt = ParsingOptions {
        allow_dtd: true,
        nodes_limit: MAX_URDF_NODES,
        ..ParsingOptions::default()
    };
    roxmltree::Document::parse_with_options(text, opt)
}

/// The reader's error as [`ModelError::UrdfXml`], at the line it names.
pub(super) fn xml_error(text: &str, e: roxmltree::Error) -> ModelError {
    let p = e.pos();
    let mut message = e.to_string();
    if let Some(cut) = message.strip_suffix(&format!(" at {}:{}", p.row, p.col)) {
        message = cut.to_string();
    }
    let (mut line, mut column) = (p.row, p.col);
    match e {
        roxmltree::Error::NodesLimitReached => {
            message = format!("more than {MAX_URDF_NODES} XML nodes");
        }
        // the reader says 1:1 for these: the end of the text is where
        roxmltree::Error::UnexpectedEndOfStream | roxmltree::Error::UnclosedRootNode => {
            line = Lines::new(text).line(text.len());
            column = u32::try_from(text.len() - text.rfind('\n').map_or(0, |i| i + 1) + 1)
                .unwrap_or(u32::MAX);
            message = format!("the text ends inside an element ({message})");
        }
        _ => {}
    }
    ModelError::UrdfXml {
        line,
        column,
        message: cut(&message, 200),
    }
}

/// Where the root element's name ends (to declare a namespace on it), if
/// the prolog is only an XML declaration, comments and processing
/// instructions.
fn root_name_end(text: &str) -> Option<usize> {
    let mut i = 0;
    loop {
        let rest = text[i..].trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}');
        i = text.len() - rest.len();
        if rest.starts_with("<?") {
            i += rest.find("?>")? + 2;
        } else if rest.starts_with("<!--") {
            i += rest.find("-->")? + 3;
        } else if rest.starts_with("<!") || !rest.starts_with('<') {
            return None;
        } else {
            let n = rest[1..].find(|c: char| c.is_whitespace() || c == '>' || c == '/')?;
            return Some(i + 1 + n);
        }
    }
}

/// A namespace prefix zfd may declare: an XML name without `:`, not
/// `xml`/`xmlns`.
fn declarable(p: &str) -> bool {
    p.chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && p.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
        && !p.eq_ignore_ascii_case("xml")
        && !p.eq_ignore_ascii_case("xmlns")
}

/// `text` with the namespace prefixes it uses but does not declare
/// declared on its root element (urdfdom does not check namespaces, so
/// URDFs in the wild use `drake:` or `xacro:` undeclared), and those
/// prefixes; `None` if the root element cannot take them (a DTD before
/// it). `first` is the prefix the reader stopped at; the others are found
/// in one scan (`<p:name` and ` p:name=`), so that the text is parsed once
/// more, not once per prefix. At most 8 prefixes; declaring one the text
/// does not use is harmless.
pub(super) fn declare_prefixes(text: &str, first: &str) -> Option<(String, Vec<String>)> {
    let mut prefixes: Vec<String> = Vec::new();
    if declarable(first) {
        prefixes.push(first.to_string());
    }
    let b = text.as_bytes();
    let name_char = |c: u8| c.is_ascii_alphanumeric() || b"_-.".contains(&c);
    for (colon, _) in text.match_indices(':') {
        if prefixes.len() >= 8 {
            break;
        }
        let start = b[..colon]
            .iter()
            .rposition(|&c| !name_char(c))
            .map_or(0, |k| k + 1);
        let before = start.checked_sub(1).map(|k| b[k]);
        let end = b[colon + 1..]
            .iter()
            .position(|&c| !name_char(c))
            .map_or(b.len(), |k| colon + 1 + k);
        let element = before == Some(b'<');
        let attribute =
            before.is_some_and(|c| c.is_ascii_whitespace()) && b.get(end) == Some(&b'=');
        if !(element || attribute) || end == colon + 1 {
            continue;
        }
        let p = &text[start..colon];
        if declarable(p)
            && !prefixes.iter().any(|q| q == p)
            && !text.contains(&format!("xmlns:{p}="))
        {
            prefixes.push(p.to_string());
        }
    }
    if prefixes.is_empty() {
        return None;
    }
    let at = root_name_end(text)?;
    let decl: String = prefixes
        .iter()
        .map(|p| format!(" xmlns:{p}=\"urn:zfd:undeclared:{p}\""))
        .collect();
    let mut cur = String::with_capacity(text.len() + decl.len());
    cur.push_str(&text[..at]);
    cur.push_str(&decl);
    cur.push_str(&text[at..]);
    Some((cur, prefixes))
}

/// Refuses elements nested deeper than [`MAX_URDF_DEPTH`].
pub(super) fn check_depth(doc: &roxmltree::Document<'_>, text: &str) -> Result<()> {
    // depth of every node, in document order (a parent comes before its
    // children): no recursion
    let mut depth: Vec<u32> = Vec::new();
    for n in doc.descendants() {
        let id = n.id().get_usize();
        let d = n.parent().map_or(0, |p| {
            depth.get(p.id().get_usize()).copied().unwrap_or(0) + 1
        });
        if depth.len() <= id {
            depth.resize(id + 1, 0);
        }
        depth[id] = d;
        if n.is_element() && d as usize > MAX_URDF_DEPTH {
            return Err(ModelError::UrdfTooDeep {
                line: Lines::new(text).line(n.range().start),
                limit: MAX_URDF_DEPTH,
            });
        }
    }
    Ok(())
}
