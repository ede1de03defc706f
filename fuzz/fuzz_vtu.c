/* fuzz_vtu.c - libFuzzer target for the VTU readers: tp_vtu_read_mesh on the
 * input as a file, then tp_vtu_read_points with the mesh's point count (or,
 * when the mesh is refused, the count the file declares). Any return code is
 * acceptable; a crash, a sanitizer report, a leak or a broken contract
 * (fuzz_one.h: e.g. an accepted mesh with an out-of-range index, the two
 * readers disagreeing) is a finding.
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
    fuzz_vtu_one(fuzz_input_file(data, size, ".vtu"), data, size);
    return 0;
}
