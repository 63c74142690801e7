//! The XML layer of the URDF reader: roxmltree under zfd's limits, its
//! errors with lines, undeclared namespace prefixes, the nesting check.

use roxmltree::ParsingOptions;

use super::{MAX_URDF_DEPTH, MAX_URDF_NODES};
use crate::error::{ModelError, Result};

/// A name cut for a message: at most 60 characters.
pub(crate) fn short(name: &str) -> String {
    cut(name, 60)
}

/// `s` cut at `max` characters.
pub(crate) fn cut(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        return s.to_string();
    }
    let head: String = s.chars().take(max).collect();
    format!("{head}...")
}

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

/// `text` with the namespace prefixes it uses but does not declare
/// declared on its root element (urdfdom does not check namespaces, so
/// URDFs in the wild use `drake:` or `xacro:` undeclared), and the
/// prefixes; `None` if that does not help (the caller reports the error).
pub(super) fn declare_prefixes(text: &str) -> Option<(String, Vec<String>)> {
    let mut cur = text.to_string();
    let mut prefixes = Vec::new();
    for _ in 0..8 {
        match parse_raw(&cur) {
            Err(roxmltree::Error::UnknownNamespace(p, _)) => {
                let ok = p
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                    && p.chars()
                        .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
                if !ok || prefixes.contains(&p) {
                    return None;
                }
                let at = root_name_end(&cur)?;
                cur.insert_str(at, &format!(" xmlns:{p}=\"urn:zfd:undeclared:{p}\""));
                prefixes.push(p);
            }
            Ok(_) => return Some((cur, prefixes)),
            Err(_) => return None,
        }
    }
    None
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
