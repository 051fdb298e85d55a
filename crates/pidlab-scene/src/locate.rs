//! Source locations: where a dotted key path sits in the TOML text (line, column).

pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Position of a dotted key path in the TOML text (array elements as `name[3]`).
pub(crate) fn locate(text: &str, key: &str) -> Option<(usize, usize)> {
    let doc = toml_edit::Document::parse(text.to_string()).ok()?;
    let mut item: &toml_edit::Item = doc.as_item();
    let mut last_span = None;
    for part in key.split('.') {
        let (name, index) = match part.find('[') {
            Some(b) => (
                &part[..b],
                part[b + 1..part.len() - 1].parse::<usize>().ok(),
            ),
            None => (part, None),
        };
        let next = item.get(name)?;
        item = next;
        if let Some(s) = item.span() {
            last_span = Some(s);
        }
        if let Some(ix) = index {
            let elem = match item {
                toml_edit::Item::ArrayOfTables(a) => a.get(ix).map(|t| (t.span(), None)),
                toml_edit::Item::Value(toml_edit::Value::Array(a)) => {
                    a.get(ix).map(|v| (v.span(), Some(())))
                }
                _ => None,
            }?;
            if let Some(s) = elem.0 {
                last_span = Some(s);
            }
            item = match item {
                toml_edit::Item::ArrayOfTables(a) => {
                    let t = a.get(ix)?;
                    // Re-borrow as an Item through the table's key lookup on the next part.
                    return locate_in_table(
                        text,
                        t,
                        key.split_once(part)
                            .map(|x| x.1.trim_start_matches('.'))
                            .unwrap_or(""),
                        last_span,
                    );
                }
                _ => item,
            };
        }
    }
    last_span.map(|s| line_col(text, s.start))
}

fn locate_in_table(
    text: &str,
    t: &toml_edit::Table,
    rest: &str,
    fallback: Option<std::ops::Range<usize>>,
) -> Option<(usize, usize)> {
    let mut span = fallback;
    if !rest.is_empty()
        && let Some(item) = t.get(rest.split('.').next().unwrap_or(""))
        && let Some(s) = item.span()
    {
        span = Some(s);
    }
    span.map(|s| line_col(text, s.start))
}

/// The dotted key path whose value contains byte `offset` of the text (the deepest one), for
/// parse errors that only carry a span (`invalid type: string "heavy", expected f64`).
pub(crate) fn key_at(text: &str, offset: usize) -> Option<String> {
    let doc = toml_edit::Document::parse(text.to_string()).ok()?;
    let mut best: Option<(usize, String)> = None;
    fn visit(
        item: &toml_edit::Item,
        path: &str,
        offset: usize,
        best: &mut Option<(usize, String)>,
    ) {
        let consider = |span: Option<std::ops::Range<usize>>,
                        best: &mut Option<(usize, String)>| {
            if let Some(s) = span
                && s.start <= offset
                && offset <= s.end
                && !path.is_empty()
            {
                let width = s.end - s.start;
                if best.as_ref().is_none_or(|(w, _)| width <= *w) {
                    *best = Some((width, path.to_string()));
                }
            }
        };
        let join = |k: &str| {
            if path.is_empty() {
                k.to_string()
            } else {
                format!("{path}.{k}")
            }
        };
        match item {
            toml_edit::Item::Table(t) => {
                for (k, v) in t.iter() {
                    visit(v, &join(k), offset, best);
                }
            }
            toml_edit::Item::ArrayOfTables(a) => {
                for (i, t) in a.iter().enumerate() {
                    for (k, v) in t.iter() {
                        visit(v, &format!("{path}[{i}].{k}"), offset, best);
                    }
                }
            }
            toml_edit::Item::Value(v) => {
                consider(v.span(), best);
                if let toml_edit::Value::InlineTable(t) = v {
                    for (k, v) in t.iter() {
                        visit(&toml_edit::Item::Value(v.clone()), &join(k), offset, best);
                    }
                }
            }
            toml_edit::Item::None => {}
        }
    }
    visit(doc.as_item(), "", offset, &mut best);
    best.map(|(_, k)| k)
}
