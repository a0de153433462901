pub fn jobs() -> Vec<super::Job> {
    Vec::new()
}
