//! A records index (id, file, pga columns: tools/fema-p695-records.py writes one) read into
//! records, for the check against the DEM, the suite design and the grid's cover.

use crate::calibration::Error;

/// The records of an index (docs/scenes.md, "Records index"; tools/fema-p695-records.py
/// writes one: id, file, pga columns), the first `count` of them: each file found relative to
/// the index's folder, read once here (so a bad one stops the command before any run, named by
/// the index's file and row), returned as an absolute path.
pub fn records(
    index: &std::path::Path,
    count: usize,
) -> Result<Vec<(String, std::path::PathBuf)>, Error> {
    Ok(read_records(index, count)?
        .into_iter()
        .map(|(id, path, _)| (id, path))
        .collect())
}

/// [`records`] with each record as read: (id, absolute path, record).
pub fn read_records(
    index: &std::path::Path,
    count: usize,
) -> Result<Vec<(String, std::path::PathBuf, pidlab_model::ground::Record)>, Error> {
    let text = std::fs::read_to_string(index).map_err(crate::calibration::io_at(index))?;
    let mut lines = text.lines().enumerate();
    let header: Vec<String> = lines
        .next()
        .map(|(_, l)| {
            fields(l)
                .into_iter()
                .map(|h| h.trim().to_string())
                .collect()
        })
        .unwrap_or_default();
    let pos = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::Range {
                path: format!("{}:1", index.display()),
                key: "header".into(),
                value: header.join(","),
                allowed: format!(
                    "a column named {name} (docs/scenes.md, \"Records index\"; \
                     tools/fema-p695-records.py writes it)"
                ),
            })
    };
    let (id, file) = (pos("id")?, pos("file")?);
    // Record files are found relative to the index (as a sweep's `[records] folder` is), and
    // returned absolute: a scene would otherwise resolve them against its own folder.
    let dir = index.parent().unwrap_or(std::path::Path::new("."));
    let mut out = Vec::new();
    for (k, l) in lines.filter(|(_, l)| !l.trim().is_empty()).take(count) {
        let f = fields(l);
        let row = format!("{}:{}", index.display(), k + 1);
        let (Some(i), Some(p)) = (f.get(id), f.get(file)) else {
            return Err(Error::Range {
                path: row,
                key: "row".into(),
                value: l.to_string(),
                allowed: format!("{} fields with id and file", header.len()),
            });
        };
        let path = dir.join(p.trim());
        let path = path.canonicalize().map_err(|e| Error::Range {
            path: row.clone(),
            key: "file".into(),
            value: format!("\"{}\"", p.trim()),
            allowed: format!(
                "a record file relative to the index's folder ({}: {e})",
                path.display()
            ),
        })?;
        // Read now, before any run: a bad record stops the command before the first DEM step.
        let record = pidlab_model::ground::read_record(&path, None).map_err(|e| Error::Range {
            path: row.clone(),
            key: "file".into(),
            value: format!("\"{}\"", p.trim()),
            allowed: format!("a readable record ({e})"),
        })?;
        out.push((i.trim().to_string(), path, record));
    }
    if out.len() < count {
        return Err(Error::Range {
            path: index.display().to_string(),
            key: "rows".into(),
            value: out.len().to_string(),
            allowed: format!(">= {count} records"),
        });
    }
    Ok(out)
}

/// The fields of a CSV line, with "quoted, fields" as Python's csv module writes them.
pub fn fields(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}
