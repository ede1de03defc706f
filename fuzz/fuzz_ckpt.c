/* fuzz_ckpt.c - libFuzzer target for the readers of `tubepath run --resume`:
 * the input is a run directory (checkpoint.json, checkpoint.bin, case.json,
 * branch.csv, events.json, cut at the line "--TPFUZZ--"; fuzz_one.h),
 * written to a fresh temporary directory, then tp_ckpt_read,
 * tp_case_json_read, tp_csv_truncate and tp_events_read on it. Any return
 * code is acceptable; a crash, a sanitizer report, a leak or a broken
 * contract (fuzz_one.h: a non-finite state accepted, a case changed on
 * error, a CSV left different from the promised prefix) is a finding.
 *
 * Seeds (fuzz/corpus_ckpt/) are real run directories, encoded with
 *   python3 - RUN_DIR OUT [fnv] <<'EOF'
 *   import json, re, sys
 *   d, out = sys.argv[1], sys.argv[2]
 *   js = open(d + "/checkpoint.json", "rb").read()
 *   bin = json.loads(js).get("bin", "checkpoint.bin")   # the slot it names
 *   js = re.sub(rb'\s*"bin":\s*"[^"]*",?', b"", js)      # the harness writes checkpoint.bin
 *   parts = [js] + [open(d + "/" + f, "rb").read()
 *                   for f in (bin, "case.json", "branch.csv", "events.json")]
 *   if sys.argv[3:] == ["fnv"]:   # let mutations of the .bin pass the checksum
 *       parts[0] = re.sub(rb'"bin_checksum":(\s*)"[0-9a-f]*"', rb'"bin_checksum":\1"#fnv"', parts[0])
 *   open(out, "wb").write(b"\n--TPFUZZ--\n".join(parts))
 *   EOF
 * from e.g. `tubepath run cases/quickstart.ini --set geometry.L_over_R0=2.5
 * --set mesh.edge=0.35 --set protocol.max_steps=2 --set output.dir=DIR`
 * (200 vertices, a 14 kB .bin).
 *
 * Built and run by fuzz/run.sh (clang -fsanitize=fuzzer,address,undefined,
 * with the library sources compiled under the same sanitizers). The
 * directory goes under $TMPDIR, which run.sh points at a tmpfs: the
 * readers fsync their rewrite of branch.csv, which on a disk would cost
 * milliseconds per input.
 */
#include "fuzz_one.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_ckpt_one(data, size);
    return 0;
}
