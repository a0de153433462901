//! docs/ipc.md documents every message's byte layout; this test reads those tables and
//! checks each field's offset and size against the Rust definitions, and each type's size.

use std::collections::BTreeMap;
use steady_ipc::*;

/// Type name -> (size, field -> (offset, size)).
type Documented = BTreeMap<String, (usize, BTreeMap<String, (usize, usize)>)>;

/// "### Name (N bytes)" followed by "| field | offset | size | ... |" rows.
fn documented() -> Documented {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/ipc.md")).unwrap();
    let mut out = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("### ") {
            let (name, size) = rest.split_once(" (").expect("### Name (N bytes)");
            let size: usize = size.trim_end_matches(" bytes)").parse().unwrap();
            out.insert(name.to_string(), (size, BTreeMap::new()));
            current = Some(name.to_string());
        } else if let (Some(name), true) = (&current, line.starts_with("| `")) {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let field = cells[1].trim_matches('`').to_string();
            let offset: usize = cells[2].parse().unwrap();
            let size: usize = cells[3].parse().unwrap();
            out.get_mut(name).unwrap().1.insert(field, (offset, size));
        }
    }
    out
}

#[test]
fn documented_layouts_match_the_rust_types() {
    let docs = documented();
    for layout in steady_ipc::layout::layouts() {
        let (name, size) = (layout.name, layout.size);
        let fields: BTreeMap<&str, (usize, usize)> = layout
            .fields
            .iter()
            .map(|(f, o, s)| (*f, (*o, *s)))
            .collect();
        let (doc_size, doc_fields) = docs
            .get(name)
            .unwrap_or_else(|| panic!("docs/ipc.md lacks ### {name}"));
        assert_eq!(
            *doc_size, size,
            "{name}: documented size {doc_size}, Rust {size}"
        );
        assert_eq!(
            doc_fields.len(),
            fields.len(),
            "{name}: documented fields {doc_fields:?}"
        );
        // No implicit padding: a foreign declaration of the documented fields is the type.
        let covered: usize = fields.values().map(|(_, len)| len).sum();
        assert_eq!(
            covered, size,
            "{name}: fields cover {covered} of {size} bytes"
        );
        for (field, (offset, len)) in fields {
            let doc = doc_fields
                .get(field)
                .unwrap_or_else(|| panic!("{name}.{field} undocumented"));
            assert_eq!(
                *doc,
                (offset, len),
                "{name}.{field}: documented (offset, size) {doc:?}, Rust ({offset}, {len})"
            );
        }
    }
}

#[test]
fn service_names_take_a_prefix_and_refuse_bad_ones() {
    let n = ServiceNames::new("test-42").unwrap();
    assert_eq!(n.encoder, "test-42/plant/encoder");
    assert_eq!(n.dac, "test-42/daemon/dac");
    assert_eq!(n.daemon_command, "test-42/daemon/command");
    assert_eq!(n.daemon_stats, "test-42/daemon/stats");
    assert_eq!(n.plant_stats, "test-42/plant/stats");
    assert_eq!(n.plant_info, "test-42/plant/info");
    assert!(ServiceNames::new("").is_err());
    assert!(
        ServiceNames::new("a/b")
            .unwrap_err()
            .to_string()
            .contains("'a/b'")
    );
    assert!(ServiceNames::new(&"x".repeat(65)).is_err());
}

#[test]
fn reasons_round_trip_and_truncate_on_a_character_boundary() {
    assert_eq!(
        Reason::new("eta = NaN is not a finite number").text(),
        "eta = NaN is not a finite number"
    );
    let long = "é".repeat(100);
    let r = Reason::new(&long);
    assert_eq!(r.text().chars().count(), 60);
    let garbage = Reason { bytes: [0xff; 120] };
    assert_eq!(garbage.text().chars().count(), 120, "lossy, never a panic");
}
