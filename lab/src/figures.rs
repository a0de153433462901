use std::path::Path;
pub fn reproduce(_out: &Path) -> Result<(), crate::LabError> {
    Ok(())
}
