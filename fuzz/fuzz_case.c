/* fuzz_case.c - libFuzzer target for the case readers: tp_case_defaults then
 * tp_case_read on the input as an INI file, then each input line through
 * tp_case_set, each followed by tp_case_validate and tp_case_to_json (what
 * `tubepath run` does with a case). Any return code is acceptable; a crash,
 * a sanitizer report, a leak or a broken contract (fuzz_one.h) is a finding.
 *
 * Built and run by fuzz/run.sh (clang -fsanitize=fuzzer,address,undefined,
 * with the library sources compiled under the same sanitizers).
 */
#define _GNU_SOURCE /* memfd_create, in fuzz_input.h */
#include "fuzz_input.h"
#include "fuzz_one.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_case_one(fuzz_input_file(data, size, ".ini"), data, size);
    return 0;
}
