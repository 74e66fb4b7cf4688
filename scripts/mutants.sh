#!/usr/bin/env bash
# A small mutation run (cargo-mutants): mutates single expressions of the code the tests claim
# to pin down and reports the mutants the tests do not kill. Slow, so not part of
# scripts/test.sh. Scopes:
#
#   scripts/mutants.sh [safety]   hand-daemon's safety supervisor (crates/hand-daemon/src/safety.rs),
#                                 against hand-daemon's unit tests and tests/safety_supervisor.rs
#   scripts/mutants.sh vm-core    vm-core's kinematics, dynamics and coordinates
#                                 (kinematics.rs, dynamics.rs, coordinate.rs), against vm-core's
#                                 unit and integration tests (add e.g. --shard 0/8 to sample)
#   scripts/mutants.sh all        both
#
# Environment: MUTANTS_JOBS (default 1: the project's machines have 2 cores), MUTANTS_TIMEOUT
# (seconds per test run, default 300), MUTANTS_OUT (default target/mutants). Extra arguments
# after the scope go to cargo-mutants (e.g. `--re 'fn filter'` or `--list`).
#
# MUTANTS_IN_PLACE=1 mutates this tree in place and reuses its target/ (no copy, no fresh
# build; do not edit the tree meanwhile).
#
# Measured here (cargo-mutants 27.1.0, in place, the safety scope narrowed with
# `--re check_energy`): 13 mutants, 13 caught, 9 min on the shared 2-core machine.
# The whole safety scope (2026-12-24, a copied tree, one job; effort mode included): 167
# mutants in 34 min (+ 8 min for the copy's first build), 157 caught, 1 unviable, 9 missed;
# 5 of those are caught since by tests added then (a switch's held actuators, the link-lost
# age, a lost link's stale count, the port's running totals, no clamp count within limits).
# The 4 left (and `|` → `^` in hold_for_shutdown) are equivalent: `|` → `^` on fault bits that
# never overlap, and `>` → `>=` against an age with 1 ns of slack.
#
# vm-core (2026-12-24, fifth session; 1171 mutants in its three files, ≈ 5 s each here, so
# sampled with cargo-mutants' --shard): `scripts/mutants.sh vm-core --shard 0/8`, 147 mutants
# in 13 min: first 100 caught, 33 missed, 14 unviable; after the tests added then
# (tests/dynamics.rs: the step against the full evaluation with inerters on derived
# coordinates, every damper kind's law by finite differences, generalized_forces alone, a free
# body's angular momentum, a compensated mass's kinetic energy, a multi-row stack, couplings
# that read robot items; compile/control.rs: each coordinate kind's loop) 133 caught, 0
# missed. A second sample (`--iterate` over the first run's output, which shards what is left
# and so draws other mutants: 133 more) left 9, killed by the same tests. Shard 1/8 after
# those: 147 mutants, 137 caught, 3 missed, 7 unviable; the 3 (a scalar gain on a 2-D
# coordinate, a constant in the tanh spring's energy) killed since (generic scalar damper,
# spring_energies_are_their_closed_forms). Shard 2/8 (mostly the generic force arms, which the
# kinds with loops of their own never reach in the step): 77 caught, 68 missed, 2 unviable;
# after dynamics.rs's every_kernel_computes_the_generic_force (the loops against the generic
# evaluation) and the closed-form spring energies and forces: 137 caught, 8 missed; of those,
# 4 killed since by hand (the gaussian spring's energy at a width the states reach, the
# rectified damper's ramp with two dampers that do not sum to a constant) and 4 equivalent
# (`>` → `>=` against 1e-300, twice; the tanh damper's ż = 0 branch, whose force is 0 · scale).
# Not run: shards 3/8 to 7/8 (≈ 13 min each).
#
# The results are in $MUTANTS_OUT/<scope>/mutants.out/ (missed.txt: the survivors, caught.txt,
# timeout.txt, unviable.txt). The exit status is cargo-mutants': 0 when every viable mutant
# was killed, 2 when some survived.
set -euo pipefail
cd "$(dirname "$0")/.."
scope="${1:-safety}"
[ $# -gt 0 ] && shift
jobs="${MUTANTS_JOBS:-1}"
timeout="${MUTANTS_TIMEOUT:-300}"
out="${MUTANTS_OUT:-target/mutants}"
version=27.1.0
if ! cargo mutants --version 2>/dev/null | grep -q "$version"; then
    cargo install cargo-mutants --locked --version "$version"
fi

run() {
    local name=$1
    shift
    mkdir -p "$out/$name"
    local status=0
    local extra=(--jobs "$jobs")
    # In place there is one tree, so one job (cargo-mutants refuses --jobs with it).
    [ "${MUTANTS_IN_PLACE:-0}" = 1 ] && extra=(--in-place)
    cargo mutants "${extra[@]}" --timeout "$timeout" --output "$out/$name" "$@" || status=$?
    [ -f "$out/$name/mutants.out/caught.txt" ] || return $status # e.g. --list
    echo "mutants ($name): $(wc -l < "$out/$name/mutants.out/caught.txt") caught," \
        "$(wc -l < "$out/$name/mutants.out/missed.txt") missed," \
        "$(wc -l < "$out/$name/mutants.out/timeout.txt") timed out," \
        "$(wc -l < "$out/$name/mutants.out/unviable.txt") unviable"
    if [ -s "$out/$name/mutants.out/missed.txt" ]; then
        echo "surviving mutants ($name):"
        sed 's/^/  /' "$out/$name/mutants.out/missed.txt"
    fi
    return $status
}

status=0
case "$scope" in
    safety | all)
        # The supervisor's own tests: hand-daemon's unit tests and the integration test of the
        # supervisor (the DDS, shared-memory and CLI tests take minutes each and add little).
        run safety -p hand-daemon --file crates/hand-daemon/src/safety.rs "$@" \
            -- --lib --test safety_supervisor || status=$?
        ;;&
    vm-core | all)
        # vm-core's unit and integration tests (2 s a run here); its one doc example adds a
        # doc-test build per mutant and checks nothing these tests do not.
        run vm-core -p vm-core \
            --file crates/vm-core/src/kinematics.rs \
            --file crates/vm-core/src/dynamics.rs \
            --file crates/vm-core/src/coordinate.rs "$@" \
            -- --lib --tests || status=$?
        ;;
    safety) ;;
    *)
        echo "mutants.sh: unknown scope '$scope' (safety, vm-core or all)" >&2
        exit 64
        ;;
esac
exit $status
