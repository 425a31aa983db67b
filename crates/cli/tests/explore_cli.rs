//! `sweep explore` as a user runs it: on a small Monte Carlo sweep of three parts the page
//! embeds every row (by `point_id`) and every column (the sweep's variables and the 12
//! measures, each with the unit of the dataset's Arrow field metadata), bit for bit; its best
//! designs are the rows `sweep report`'s best-designs table shows; `sweep report` writes the
//! page too and links it; a folder that is not a sweep dataset is refused with a clear message.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use base64::Engine as _;
use common::{
    assert_clear_error, f64_column, leftovers, ok, parquet_parts, quick_monte_carlo, read_table, s,
    str_column, sweep, sweep_out, u64_column, unit_of, write,
};

/// The JSON of the page's `<script id="data">`.
fn page_data(page: &Path) -> serde_json::Value {
    let html = std::fs::read_to_string(page).unwrap();
    let start = html
        .find("<script type=\"application/json\" id=\"data\">")
        .expect("a data script")
        + "<script type=\"application/json\" id=\"data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end].replace("<\\/", "</")).unwrap()
}

/// The `f64` values of a base64 little-endian column.
fn floats(v: &serde_json::Value) -> Vec<f64> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(v.as_str().unwrap())
        .unwrap();
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[test]
fn explore_embeds_every_row_and_column_and_the_reports_best_designs() {
    let tmp = tempfile::tempdir().unwrap();
    let yaml = write(tmp.path(), "mc.yaml", &quick_monte_carlo("mc", 5, 12, 5));
    let out = tmp.path().join("mc");
    ok(&sweep_out("run", &yaml, &out, &["--quiet"]));
    let printed = ok(&sweep(&["explore", s(&out)]));
    let page = out.join("explore.html");
    assert_eq!(
        printed.trim(),
        format!("wrote {} (12 rows)", page.display())
    );
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));

    // the dataset's rows, every part, by point_id
    let parts = parquet_parts(&out);
    assert_eq!(parts.len(), 3);
    let tables: Vec<_> = parts.iter().map(|p| read_table(p)).collect();
    let data = page_data(&page);
    assert_eq!(data["rows"], 12);
    assert_eq!(data["total_rows"], 12);
    let ids = floats(&data["point_id"]);
    let levels: Vec<String> = data["status_levels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let status = base64::engine::general_purpose::STANDARD
        .decode(data["status"].as_str().unwrap())
        .unwrap();
    let columns = data["columns"].as_array().unwrap();
    let names: Vec<&str> = columns
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    let mut expected = vec!["flywheel_inertia_kgm2", "speed_rpm"];
    expected.extend(drivesweep_model::MEASURE_NAMES);
    assert_eq!(names, expected);
    let row_of: BTreeMap<u64, usize> = ids
        .iter()
        .enumerate()
        .map(|(k, id)| (*id as u64, k))
        .collect();
    assert_eq!(row_of.len(), 12, "each point_id once");
    for t in &tables {
        let pid = u64_column(t, "point_id");
        let st = str_column(t, "status");
        for r in 0..t.num_rows() {
            let k = row_of[&pid.value(r)];
            assert_eq!(levels[status[k] as usize], st.value(r));
        }
        for c in columns {
            let name = c["name"].as_str().unwrap();
            let unit = unit_of(t, name).expect("every column has a unit");
            assert_eq!(c["unit"], unit, "{name}");
            let want = if unit == "-" {
                name.to_string()
            } else {
                format!("{name} [{unit}]")
            };
            assert_eq!(c["label"], want.as_str());
            let values = floats(&c["values"]);
            let col = f64_column(t, name);
            for r in 0..t.num_rows() {
                let k = row_of[&pid.value(r)];
                assert_eq!(
                    values[k].to_bits(),
                    col.value(r).to_bits(),
                    "{name} row {r}"
                );
            }
        }
    }

    // `sweep report` writes the page too, links it, and tabulates the page's best designs
    ok(&sweep(&["report", s(&out)]));
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("<a href=\"explore.html\">explore.html</a>"));
    let table = &report[report.find("<h2>Best designs").unwrap()..];
    let table = &table[..table.find("</table>").unwrap()];
    // the rows after the header row (the text before the first <tr> and the header itself)
    let rows: Vec<&str> = table.split("<tr>").collect();
    let best_in_report: Vec<u64> = rows[2..]
        .iter()
        .map(|row| {
            let cells: Vec<&str> = row.split("<td>").collect();
            cells[2].split("</td>").next().unwrap().parse().unwrap()
        })
        .collect();
    assert_eq!(best_in_report.len(), 10);
    let best_in_page: Vec<u64> = page_data(&page)["best"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(best_in_page, best_in_report);
}

#[test]
fn above_max_rows_the_page_holds_an_evenly_spaced_subsample_and_the_best_designs() {
    let tmp = tempfile::tempdir().unwrap();
    let yaml = write(tmp.path(), "mc.yaml", &quick_monte_carlo("mc", 9, 30, 7));
    let out = tmp.path().join("mc");
    ok(&sweep_out("run", &yaml, &out, &["--quiet"]));
    ok(&sweep(&["report", s(&out)]));
    let best: Vec<u64> = page_data(&out.join("explore.html"))["best"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(best.len(), 10);
    let printed = ok(&sweep(&["explore", s(&out), "--max-rows", "6"]));
    // the dataset's point_ids in dataset order (parts by name, rows in order)
    let parts = parquet_parts(&out);
    let order: Vec<u64> = parts
        .iter()
        .flat_map(|p| {
            let t = read_table(p);
            let c = u64_column(&t, "point_id");
            (0..t.num_rows()).map(|r| c.value(r)).collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(order.len(), 30);
    // every fifth row (30 rows to 6: rows 4, 9, …, 29), then the best designs
    let mut want: Vec<u64> = (0..30).filter(|k| k % 5 == 4).map(|k| order[k]).collect();
    want.extend(&best);
    want.sort();
    want.dedup();
    let data = page_data(&out.join("explore.html"));
    let mut got: Vec<u64> = floats(&data["point_id"])
        .iter()
        .map(|v| *v as u64)
        .collect();
    got.sort();
    assert_eq!(got, want);
    assert_eq!(data["total_rows"], 30);
    assert!(printed.contains(&format!(
        "({} of 30 rows, evenly spaced, and the best designs)",
        want.len()
    )));
    let html = std::fs::read_to_string(out.join("explore.html")).unwrap();
    assert!(html.contains(&format!(
        "an evenly spaced subsample: {} of the dataset's 30 rows",
        want.len()
    )));
    assert_clear_error(
        &sweep(&["explore", s(&out), "--max-rows", "0"]),
        &["--max-rows"],
    );
}

#[test]
fn explore_refuses_a_folder_that_is_not_a_sweep_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    assert_clear_error(
        &sweep(&["explore", s(&empty)]),
        &[
            "is not a result folder",
            "sweep.yaml + points/part-*.parquet",
        ],
    );
    assert!(!empty.join("explore.html").exists());
    assert_clear_error(
        &sweep(&["explore", s(&tmp.path().join("absent"))]),
        &["is not a folder"],
    );
    // one simulation is a result folder, but no sweep dataset
    let sim = tmp.path().join("sim");
    ok(&sweep(&["simulate", "--out", s(&sim)]));
    assert_clear_error(
        &sweep(&["explore", s(&sim)]),
        &["is not a sweep dataset", "one simulation"],
    );
    assert!(!sim.join("explore.html").exists());
}
