#!/usr/bin/env bash
# make test-stress: the whole suite under load, as CI and other engineers' runs meet it.
#
# Clones the committed HEAD into STRESS_CLONES (default 2) fresh directories,
# then runs `make test` in all of them at the same time, STRESS_ROUNDS
# (default 3) rounds in a row (the first round includes each clone's set-up).
# Every failing test is reported with its id, clone and round; the last line
# is the verdict. Exit status 0 only when every run of every round passed.
# Uncommitted changes are not tested (the clones are of HEAD).
# STRESS_KEEP=1 keeps the clones (default: removed, logs kept).
set -u -o pipefail

ROUNDS=${STRESS_ROUNDS:-3}
CLONES=${STRESS_CLONES:-2}
root=$(git rev-parse --show-toplevel)
head=$(git -C "$root" rev-parse HEAD)
work=$(mktemp -d "${TMPDIR:-/tmp}/toas-test-stress.XXXXXX")
logs="$work/logs"
mkdir -p "$logs"
echo "test-stress: $CLONES clones of $(git -C "$root" rev-parse --short HEAD), $ROUNDS rounds; logs in $logs"

for c in $(seq 1 "$CLONES"); do
    dir="$work/clone$c"
    git clone --quiet --no-checkout "$root" "$dir" && git -C "$dir" checkout --quiet --detach "$head" \
        || { echo "test-stress: FAIL: could not clone $root at $head"; exit 1; }
done

failures=0
runs_failed=0
for r in $(seq 1 "$ROUNDS"); do
    start=$(date +%s)
    pids=()
    for c in $(seq 1 "$CLONES"); do
        # Each run claims its own ROS domain (test/conftest.py): no TOAS_TEST_DOMAIN_ID.
        ( cd "$work/clone$c" && env -u TOAS_TEST_DOMAIN_ID nice make test PYTEST_ARGS="-q -rfE -p no:cacheprovider" \
            > "$logs/round$r-clone$c.log" 2>&1 ) &
        pids+=($!)
    done
    round_failed=0
    for c in $(seq 1 "$CLONES"); do
        wait "${pids[$((c - 1))]}"
        rc=$?
        log="$logs/round$r-clone$c.log"
        # pytest -q ends with "N passed, M skipped in T s (h:mm:ss)", without '='.
        summary=$(grep -E '^=* *[0-9]+ (passed|failed|error).* in [0-9.]+s' "$log" | tail -1 | tr -d '=' | sed 's/^ *//; s/ *$//')
        if [ "$rc" -eq 0 ]; then
            echo "round $r clone $c: ok (${summary:-no pytest summary})"
            continue
        fi
        round_failed=1
        runs_failed=$((runs_failed + 1))
        ids=$(grep -E '^(FAILED|ERROR) ' "$log" | sed -E 's/ - .*//' | sort -u)
        if [ -z "$ids" ]; then
            failures=$((failures + 1))
            echo "round $r clone $c: FAIL make test exit $rc without a failing test id (see $log):"
            tail -5 "$log" | sed 's/^/    /'
        else
            n=$(printf '%s\n' "$ids" | wc -l)
            failures=$((failures + n))
            echo "round $r clone $c: FAIL make test exit $rc (${summary:-no pytest summary})"
            printf '%s\n' "$ids" | sed "s/^/    round $r clone $c: /"
        fi
    done
    echo "round $r: $([ $round_failed -eq 0 ] && echo passed || echo FAILED) in $(( $(date +%s) - start )) s"
done

if [ "${STRESS_KEEP:-0}" != 1 ]; then
    for c in $(seq 1 "$CLONES"); do rm -rf "$work/clone$c"; done
fi
total=$((ROUNDS * CLONES))
if [ "$runs_failed" -eq 0 ]; then
    echo "test-stress: PASS: $total of $total runs passed ($ROUNDS rounds x $CLONES parallel clones)"
    exit 0
fi
echo "test-stress: FAIL: $runs_failed of $total runs failed, $failures failing test ids (logs in $logs)"
exit 1
