//! The output files of `testbench sweep` and `testbench montecarlo` assembled from pieces:
//! every work item's output (its JSON text, its CSV row) rendered on its own, and the files
//! put together from those pieces exactly as serde_json and the csv crate write the whole,
//! so that pieces rendered anywhere make the same bytes.

use serde::Serialize;

/// Pretty JSON assembled from pieces, exactly as `serde_json::to_string_pretty` writes the
/// whole value: two-space indent, `"key": value`, `[]` and `{}` when empty. Every piece is a
/// value's pretty text at depth 0; it is indented where it is placed (a JSON string never
/// holds a raw newline, so every newline of a piece is one of the layout's).
pub mod pretty {
    use serde::Serialize;

    /// A value's pretty JSON text.
    pub fn value<T: Serialize + ?Sized>(v: &T) -> serde_json::Result<String> {
        serde_json::to_string_pretty(v)
    }

    fn indented(piece: &str) -> String {
        piece.replace('\n', "\n  ")
    }

    /// An array of pieces.
    pub fn array<S: AsRef<str>>(items: &[S]) -> String {
        if items.is_empty() {
            return "[]".into();
        }
        let body: Vec<String> = items.iter().map(|i| format!("  {}", indented(i.as_ref()))).collect();
        format!("[\n{}\n]", body.join(",\n"))
    }

    /// An object of (key, piece) fields, in order.
    pub fn object<K: AsRef<str>, S: AsRef<str>>(fields: &[(K, S)]) -> serde_json::Result<String> {
        if fields.is_empty() {
            return Ok("{}".into());
        }
        let mut body = Vec::with_capacity(fields.len());
        for (k, v) in fields {
            body.push(format!(
                "  {}: {}",
                serde_json::to_string(k.as_ref())?,
                indented(v.as_ref())
            ));
        }
        Ok(format!("{{\n{}\n}}", body.join(",\n")))
    }
}

/// One record (line) of a CSV file as the `csv` crate writes it, without the header.
pub fn csv_record<T: Serialize>(row: &T) -> anyhow::Result<String> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.serialize(row)?;
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("csv: {}", e.error()))?;
    Ok(String::from_utf8(bytes)?)
}

/// The header line the `csv` crate writes before the first row of type `T` (taken from a
/// default row: the header holds only the field names).
pub fn csv_header<T: Serialize + Default>() -> anyhow::Result<String> {
    let row = T::default();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(&row)?;
    let all = String::from_utf8(w.into_inner().map_err(|e| anyhow::anyhow!("csv: {}", e.error()))?)?;
    let record = csv_record(&row)?;
    all.strip_suffix(record.as_str())
        .map(str::to_owned)
        .ok_or_else(|| anyhow::anyhow!("csv: the header is not a prefix of the first row"))
}

/// A CSV file of records: the header and the records, or nothing at all when there are none
/// (as the `csv` crate writes a file with no rows).
pub fn csv_text<S: AsRef<str>>(header: &str, records: impl IntoIterator<Item = S>) -> String {
    let mut text = String::new();
    for r in records {
        if text.is_empty() {
            text.push_str(header);
        }
        text.push_str(r.as_ref());
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Inner {
        x: f64,
        empty: Vec<u8>,
        nothing: Option<f64>,
        map: BTreeMap<String, f64>,
    }

    #[derive(Serialize)]
    struct Whole {
        name: String,
        items: Vec<Inner>,
        none: Vec<Inner>,
        nested: Vec<Vec<u8>>,
    }

    #[test]
    fn pretty_pieces_assemble_to_serde_json_pretty() {
        let inner = |x: f64| Inner {
            x,
            empty: vec![],
            nothing: None,
            map: [("a\nb".to_string(), 1.5), ("c".to_string(), f64::NAN)]
                .into_iter()
                .collect(),
        };
        let whole = Whole {
            name: "a \"quoted\"\nname".into(),
            items: vec![inner(1.0), inner(f64::INFINITY), inner(-0.0)],
            none: vec![],
            nested: vec![vec![1, 2], vec![]],
        };
        let expected = serde_json::to_string_pretty(&whole).expect("json");
        let items: Vec<String> = whole.items.iter().map(|i| pretty::value(i).expect("json")).collect();
        let nested: Vec<String> = whole.nested.iter().map(|i| pretty::value(i).expect("json")).collect();
        let assembled = pretty::object(&[
            ("name", pretty::value(&whole.name).expect("json")),
            ("items", pretty::array(&items)),
            ("none", pretty::array::<String>(&[])),
            ("nested", pretty::array(&nested)),
        ])
        .expect("json");
        assert_eq!(assembled, expected);
        assert_eq!(pretty::object::<&str, &str>(&[]).expect("json"), "{}");
    }

    #[derive(Serialize, Default)]
    struct Row<'a> {
        a: f64,
        b: Option<f64>,
        c: &'a str,
        d: bool,
    }

    #[test]
    fn csv_pieces_assemble_to_the_csv_writer() {
        let rows = [
            Row {
                a: 1.5,
                b: None,
                c: "x, \"y\"",
                d: true,
            },
            Row {
                a: f64::NAN,
                b: Some(f64::NEG_INFINITY),
                c: "line\nbreak",
                d: false,
            },
        ];
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &rows {
            w.serialize(r).expect("csv");
        }
        let expected = String::from_utf8(w.into_inner().expect("csv")).expect("utf-8");
        let header = csv_header::<Row>().expect("header");
        assert_eq!(header, "a,b,c,d\n");
        let records: Vec<String> = rows.iter().map(|r| csv_record(r).expect("csv")).collect();
        assert_eq!(csv_text(&header, &records), expected);
        assert_eq!(csv_text::<&str>(&header, []), "");
    }
}
