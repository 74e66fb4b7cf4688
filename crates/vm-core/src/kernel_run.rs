//! Runs of consecutive items that one specialised kernel evaluates: the step loops over the
//! runs and dispatches once per run instead of once per item.

/// Items `start..end` (in evaluation order) that kernel `kernel` evaluates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KernelRun<K> {
    pub kernel: K,
    pub start: usize,
    pub end: usize,
}

/// Splits `items` into maximal runs of one kernel (`kernel_of` each item). The evaluation
/// order is unchanged.
pub(crate) fn kernel_runs<T, K: Copy + PartialEq>(items: &[T], kernel_of: impl Fn(&T) -> K) -> Vec<KernelRun<K>> {
    let mut runs: Vec<KernelRun<K>> = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let kernel = kernel_of(item);
        match runs.last_mut() {
            Some(run) if run.kernel == kernel => run.end = i + 1,
            _ => runs.push(KernelRun {
                kernel,
                start: i,
                end: i + 1,
            }),
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_maximal_and_cover_every_item_in_order() {
        let runs = kernel_runs(&[1, 1, 2, 2, 2, 1, 3], |&k| k);
        let spans: Vec<_> = runs.iter().map(|r| (r.kernel, r.start, r.end)).collect();
        assert_eq!(spans, [(1, 0, 2), (2, 2, 5), (1, 5, 6), (3, 6, 7)]);
        assert!(kernel_runs(&[] as &[i32], |&k| k).is_empty());
    }
}
