//! A guard around calls into redb on a file we did not write: redb may panic on some damage its
//! checks do not catch, and a damaged file must be an error that names it, never a crash or a
//! page of trace. [`guarded`] turns such a panic into its message; [`is_guarded`] lets a
//! process-wide panic hook (the CLI's) stay silent about a panic that is being handled.

use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};

thread_local! {
    static GUARDED: Cell<u32> = const { Cell::new(0) };
}

/// Runs `f`; a panic inside it comes back as `Err(message)`.
pub fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    GUARDED.set(GUARDED.get() + 1);
    let result = catch_unwind(AssertUnwindSafe(f));
    GUARDED.set(GUARDED.get().saturating_sub(1));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".to_string())
            .replace('\n', " ")
    })
}

/// True while this thread runs inside [`guarded`].
pub fn is_guarded() -> bool {
    GUARDED.get() > 0
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_its_message_and_the_guard_is_left() {
        let result: Result<(), String> = guarded(|| panic!("page 7\nis bad"));
        assert_eq!(result.unwrap_err(), "page 7 is bad");
        assert!(!is_guarded());
        assert!(guarded(is_guarded).unwrap());
    }
}
