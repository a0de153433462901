//! Prints every message's layout as one JSON array (steady_ipc::layout), for clients in
//! other languages to check their declarations against.

fn main() {
    let all: Vec<String> = steady_ipc::layout::layouts()
        .iter()
        .map(|l| l.to_json())
        .collect();
    println!("[{}]", all.join(","));
}
