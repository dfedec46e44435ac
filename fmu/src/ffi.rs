//! What both C interfaces share: the instance behind the opaque pointer, calls guarded
//! so that no panic crosses the boundary, C strings and resource locations.

use crate::instance::{CallResult, Instance, Status};
use std::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// Runs `f` on the instance behind `ptr`: an error is logged and returned as
/// `Status::Error`; a panic (a bug) marks the instance failed.
pub(crate) fn call(ptr: *mut c_void, f: impl FnOnce(&mut Instance) -> CallResult) -> Status {
    if ptr.is_null() {
        return Status::Error;
    }
    // SAFETY: a non-null instance pointer is one this library returned from
    // instantiation and has not freed (the FMI calling sequence guarantees it).
    let inst = unsafe { &mut *(ptr as *mut Instance) };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(())) => Status::Ok,
        Ok(Err(message)) => {
            inst.log(Status::Error, &message);
            Status::Error
        }
        Err(panic) => {
            inst.fail();
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            inst.log(
                Status::Error,
                &format!("internal error: {what}; please report it"),
            );
            Status::Error
        }
    }
}

/// Like [`call`] for functions without an instance argument's status (instantiation,
/// free): `None` on panic.
pub(crate) fn guarded<T>(f: impl FnOnce() -> T) -> Option<T> {
    catch_unwind(AssertUnwindSafe(f)).ok()
}

/// Frees an instance created by instantiation.
pub(crate) fn free(ptr: *mut c_void) {
    if !ptr.is_null() {
        // SAFETY: as in `call`; FMI calls free once per instance.
        let _ = guarded(|| drop(unsafe { Box::from_raw(ptr as *mut Instance) }));
    }
}

/// A C string argument (`None` for a null pointer or invalid UTF-8).
pub(crate) fn text<'a>(s: *const c_char) -> Option<&'a str> {
    if s.is_null() {
        return None;
    }
    // SAFETY: FMI passes NUL-terminated strings that live for the call.
    unsafe { CStr::from_ptr(s) }.to_str().ok()
}

/// A C array argument as a slice (empty for a null pointer with length 0).
pub(crate) fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    match (p.is_null(), n) {
        (_, 0) => Some(&[]),
        (true, _) => None,
        // SAFETY: FMI passes arrays of the stated length.
        (false, n) => Some(unsafe { std::slice::from_raw_parts(p, n) }),
    }
}

pub(crate) fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    match (p.is_null(), n) {
        (_, 0) => Some(&mut []),
        (true, _) => None,
        // SAFETY: as in `slice`.
        (false, n) => Some(unsafe { std::slice::from_raw_parts_mut(p, n) }),
    }
}

/// Gets `vrs` into `values` one by one.
pub(crate) fn get_all(inst: &mut Instance, vrs: &[u32], values: &mut [f64]) -> CallResult {
    if vrs.len() != values.len() {
        return Err(format!(
            "{} value references but room for {} values (all variables are scalars)",
            vrs.len(),
            values.len()
        ));
    }
    for (vr, v) in vrs.iter().zip(values) {
        *v = inst.get(*vr)?;
    }
    Ok(())
}

pub(crate) fn set_all(inst: &mut Instance, vrs: &[u32], values: &[f64]) -> CallResult {
    if vrs.len() != values.len() {
        return Err(format!(
            "{} value references but {} values (all variables are scalars)",
            vrs.len(),
            values.len()
        ));
    }
    for (vr, v) in vrs.iter().zip(values) {
        inst.set(*vr, *v)?;
    }
    Ok(())
}

/// Variables of a type this FMU has none of: only empty requests succeed.
pub(crate) fn none_of(type_name: &str, n: usize) -> CallResult {
    if n == 0 {
        Ok(())
    } else {
        Err(format!(
            "this FMU has no {type_name} variables (all its variables are Float64/Real)"
        ))
    }
}

/// The resources folder from FMI 3's path or FMI 2's `file:` URI.
pub(crate) fn resources_dir(location: &str) -> PathBuf {
    let path = match location.strip_prefix("file:") {
        Some(rest) => {
            let rest = rest
                .strip_prefix("//localhost")
                .or_else(|| rest.strip_prefix("//"))
                .unwrap_or(rest);
            percent_decode(rest)
        }
        None => location.to_string(),
    };
    PathBuf::from(path)
}

fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (bytes[i], hex) {
            (b'%', Some(b)) => {
                out.push(b);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::resources_dir;
    use std::path::PathBuf;

    #[test]
    fn resource_locations_become_paths() {
        let p = PathBuf::from("/tmp/my fmu/resources");
        assert_eq!(resources_dir("file:///tmp/my%20fmu/resources"), p);
        assert_eq!(resources_dir("file:/tmp/my%20fmu/resources"), p);
        assert_eq!(resources_dir("file://localhost/tmp/my%20fmu/resources"), p);
        assert_eq!(resources_dir("/tmp/my fmu/resources"), p);
    }
}
