#!/bin/sh
# fuzz/run.sh [SECONDS] - builds the libFuzzer targets for every file
# tubepath reads (fuzz_case: case files and --set; fuzz_vtu: VTU states;
# fuzz_ckpt: the run directory of --resume, i.e. checkpoint.json/.bin,
# case.json and branch.csv) and runs each for SECONDS (default 60), all at
# once: the wall time is SECONDS whatever the number of cores (on two, the
# three share them).
#
# The library sources the readers need are compiled here, into build/fuzz/,
# with the same sanitizers as the targets (address, undefined, and fuzzer
# coverage): a sanitizer only sees code it instrumented. Nothing of the
# normal build is touched. The targets link against nothing but inih, cJSON
# and libm (checked with nm: core, io, mesh and the resume readers of
# src/run/resume_read.c need no other module).
#
# Seeds: fuzz/corpus_<kind>/, plus cases/ and tests/cases_bad/ for the case
# parser. Inputs the fuzzer finds interesting go to build/fuzz/corpus_<target>/
# (kept between runs, never committed), so the seed directories stay small.
# Temporary files (fuzz_ckpt's run directories, the memfd fallback) go to a
# directory on /dev/shm when there is one, removed at exit: the resume
# readers fsync their rewrite of branch.csv, which on a disk costs
# milliseconds an input.
# Every crash, leak, timeout or out-of-memory input is copied to
# fuzz/crashes/<target>-<sha1> (replayed by tests/test_fuzz_regress.c) and
# the script exits 1. Exit 2: no clang/libFuzzer, or the build failed.
#
# Needs clang and libFuzzer (Debian: clang, libclang-rt-14-dev).
# Environment: CC (default clang), FUZZ_FLAGS (extra libFuzzer flags).
set -eu
cd "$(dirname "$0")/.."

SECONDS_EACH=${1:-60}
case $SECONDS_EACH in '' | *[!0-9]*) echo "usage: fuzz/run.sh [SECONDS]" >&2; exit 2 ;; esac
CC=${CC:-clang}
case $CC in cc | gcc*) CC=clang ;; esac   # make's default CC is no libFuzzer compiler
OUT=build/fuzz
if ! command -v "$CC" >/dev/null 2>&1; then
    echo "fuzz/run.sh: $CC not found; install clang and libclang-rt-14-dev" >&2
    exit 2
fi

CFLAGS="-std=c11 -O1 -g -fno-omit-frame-pointer -Wall -Wextra -Wshadow -Wno-unused-parameter
 -Wno-unknown-pragmas -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -Iinclude -Isrc
 -I/usr/include/suitesparse"
# -fno-sanitize-recover: UBSan's report must end the run, or libFuzzer keeps
# no input for it.
SAN="-fsanitize=address,undefined -fno-sanitize-recover=all"
LIB_SRC="src/core/core.c $(ls src/io/*.c) src/mesh/mesh.c src/mesh/topology.c src/run/resume_read.c"
LIBS="-linih -lcjson -lm"
TARGETS="fuzz_case fuzz_vtu fuzz_ckpt"

mkdir -p "$OUT/obj"
objs=""
for src in $LIB_SRC; do
    obj="$OUT/obj/$(echo "${src%.c}" | tr / _).o"
    # shellcheck disable=SC2086
    $CC $CFLAGS $SAN -fsanitize=fuzzer-no-link -c "$src" -o "$obj" || exit 2
    objs="$objs $obj"
done
for t in $TARGETS; do
    # shellcheck disable=SC2086
    $CC $CFLAGS $SAN -fsanitize=fuzzer "fuzz/$t.c" $objs $LIBS -o "$OUT/$t" || exit 2
done

# detect_leaks: a leak is a finding like a crash. The readers' error paths
# are exactly where leaks hide.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
TMPDIR=$(mktemp -d /dev/shm/tubepath-fuzz.XXXXXX 2>/dev/null) || { TMPDIR="$PWD/$OUT/tmp"; mkdir -p "$TMPDIR"; }
export TMPDIR
# A sanitizer's kill leaves a target's directory behind; this removes it.
trap 'rm -rf "${TMPDIR:?}"' EXIT

pids=""
for t in $TARGETS; do
    kind=${t#fuzz_}
    seeds="fuzz/corpus_$kind"
    [ "$kind" = case ] && seeds="$seeds cases tests/cases_bad"
    rm -rf "$OUT/artifacts/$t"
    mkdir -p "$OUT/corpus_$t" "$OUT/artifacts/$t"
    # -timeout 10 s: a good input takes milliseconds, so anything near the
    # bound is a hang. -rss_limit_mb also bounds single allocations, which
    # catches a reader trusting a size written in the file.
    # shellcheck disable=SC2086
    "$OUT/$t" -max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=2048 \
        -use_value_profile=1 -dict="fuzz/$kind.dict" -print_final_stats=1 \
        -artifact_prefix="$OUT/artifacts/$t/" ${FUZZ_FLAGS:-} \
        "$OUT/corpus_$t" $seeds >"$OUT/$t.log" 2>&1 &
    pids="$pids $!"
done
status=0
for p in $pids; do wait "$p" || status=1; done

found=0
for t in $TARGETS; do
    echo "== $t: $(grep -E '^stat::number_of_executed_units' "$OUT/$t.log" | awk '{print $2}') runs," \
         "$(grep -Eo 'cov: [0-9]+' "$OUT/$t.log" | tail -1), log $OUT/$t.log"
    for a in "$OUT/artifacts/$t"/*; do
        [ -f "$a" ] || continue
        name=$(basename "$a")
        case $name in slow-unit-*) echo "   slow input (not a failure): $a"; continue ;; esac
        dest="fuzz/crashes/$t-${name#*-}"
        cp "$a" "$dest"
        echo "   FOUND ${name%%-*}: $dest"
        found=1
    done
done
if [ "$found" -ne 0 ]; then
    echo "fuzz/run.sh: findings kept in fuzz/crashes/ (see the logs for stacks)" >&2
    exit 1
fi
if [ "$status" -ne 0 ]; then
    echo "fuzz/run.sh: a fuzzer failed without an input to keep (see the logs)" >&2
    exit 1
fi
echo "fuzz/run.sh: no findings in ${SECONDS_EACH} s per target"
