//! Users' and groups' names and numbers, and this process's groups (libc's reentrant
//! lookups).

use std::ffi::CString;

/// A user's name and primary group from the user database; None if it has no entry.
fn passwd_of(uid: u32) -> Option<(CString, u32)> {
    let mut buffer = vec![0u8; 16 * 1024];
    let mut passwd: libc::passwd = unsafe { std::mem::zeroed() };
    let mut result: *mut libc::passwd = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the call and the buffer's length is passed.
    let rc = unsafe {
        libc::getpwuid_r(
            uid,
            &mut passwd,
            buffer.as_mut_ptr().cast(),
            buffer.len(),
            &mut result,
        )
    };
    if rc != 0 || result.is_null() {
        return None;
    }
    // SAFETY: getpwuid_r filled pw_name with a NUL-terminated string inside buffer.
    let name = unsafe { std::ffi::CStr::from_ptr(passwd.pw_name) }.to_owned();
    Some((name, passwd.pw_gid))
}

/// A user's name, or its number.
pub fn user_name(uid: u32) -> String {
    passwd_of(uid).map_or_else(
        || uid.to_string(),
        |(name, _)| name.to_string_lossy().into_owned(),
    )
}

/// Whether this process has `gid` as its effective or a supplementary group.
pub fn in_group(gid: u32) -> bool {
    // SAFETY: getegid has no preconditions.
    if unsafe { libc::getegid() } == gid {
        return true;
    }
    let mut groups = [0 as libc::gid_t; 256];
    // SAFETY: the buffer holds 256 entries and its length is passed.
    let n = unsafe { libc::getgroups(groups.len() as libc::c_int, groups.as_mut_ptr()) };
    n > 0 && groups[..n as usize].contains(&gid)
}

/// A group's name, or its number when the system has no name for it.
pub fn group_name(gid: u32) -> String {
    let mut buffer = vec![0u8; 16 * 1024];
    let mut group: libc::group = unsafe { std::mem::zeroed() };
    let mut result: *mut libc::group = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the call and the buffer's length is passed.
    let rc = unsafe {
        libc::getgrgid_r(
            gid,
            &mut group,
            buffer.as_mut_ptr().cast(),
            buffer.len(),
            &mut result,
        )
    };
    if rc == 0 && !result.is_null() {
        // SAFETY: getgrgid_r filled gr_name with a NUL-terminated string inside buffer.
        unsafe { std::ffi::CStr::from_ptr(group.gr_name) }
            .to_string_lossy()
            .into_owned()
    } else {
        gid.to_string()
    }
}

/// A group's number from its name or number.
pub fn group_id(name: &str) -> Option<u32> {
    if let Ok(gid) = name.parse() {
        return Some(gid);
    }
    let c_name = CString::new(name).ok()?;
    let mut buffer = vec![0u8; 16 * 1024];
    let mut group: libc::group = unsafe { std::mem::zeroed() };
    let mut result: *mut libc::group = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the call and the buffer's length is passed.
    let rc = unsafe {
        libc::getgrnam_r(
            c_name.as_ptr(),
            &mut group,
            buffer.as_mut_ptr().cast(),
            buffer.len(),
            &mut result,
        )
    };
    (rc == 0 && !result.is_null()).then_some(group.gr_gid)
}

/// Whether user `uid` has `gid` as its primary or a supplementary group, as the system's
/// group database says (the groups a login of that user would get).
pub fn user_in_group(uid: u32, gid: u32) -> bool {
    let Some((name, primary)) = passwd_of(uid) else {
        return false;
    };
    if primary == gid {
        return true;
    }
    let mut groups = vec![0 as libc::gid_t; 1024];
    let mut n = groups.len() as libc::c_int;
    // SAFETY: name is NUL-terminated; groups holds n entries.
    let rc = unsafe { libc::getgrouplist(name.as_ptr(), primary, groups.as_mut_ptr(), &mut n) };
    rc >= 0 && groups[..n.max(0) as usize].contains(&gid)
}
