/* fuzz_input.h - a fuzzer's bytes as a file, for readers that take a path
 * (tp_case_read and the VTU readers open and read the file themselves, so
 * fmemopen cannot stand in).
 *
 * One file per process, rewritten for every input: libFuzzer runs inputs one
 * after another in a process, and -jobs/-fork workers are processes with
 * files of their own. It is an anonymous memory file (memfd_create), opened
 * by the readers as /proc/self/fd/N: nothing to clean up after a sanitizer
 * kills the process, and no disk in the loop (a file on ext4, truncated and
 * rewritten per input, made the fuzzers ten times slower). Without memfd the
 * file is $TMPDIR/tubepath-fuzz-XXXXXX<suffix> (/tmp without TMPDIR),
 * removed at exit. The state is static because LLVMFuzzerTestOneInput has no
 * context argument; it is harness state, not library state.
 *
 * Needs _GNU_SOURCE (memfd_create) before the first system header: the
 * targets define it on their first line.
 *
 * Failure modes: a file that cannot be created or written aborts with a
 * message; that is a broken environment, not a finding.
 */
#ifndef TP_FUZZ_INPUT_H
#define TP_FUZZ_INPUT_H

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

static char fuzz_path[4096];

static void fuzz_input_remove(void) { unlink(fuzz_path); }

static void fuzz_input_die(const char *what)
{
    fprintf(stderr, "fuzz: cannot %s %s: %s\n", what, fuzz_path, strerror(errno));
    abort();
}

static int fuzz_input_open(const char *suffix)
{
    int fd = memfd_create("tubepath-fuzz", 0);
    if (fd >= 0) {
        snprintf(fuzz_path, sizeof fuzz_path, "/proc/self/fd/%d", fd);
        if (access(fuzz_path, R_OK) == 0) return fd;
        close(fd);
    }
    const char *dir = getenv("TMPDIR");
    snprintf(fuzz_path, sizeof fuzz_path, "%s/tubepath-fuzz-XXXXXX%s", dir && *dir ? dir : "/tmp",
             suffix);
    fd = mkstemps(fuzz_path, (int)strlen(suffix));
    if (fd < 0) fuzz_input_die("create");
    atexit(fuzz_input_remove);
    return fd;
}

/* The path of a file holding exactly data[0..size). */
static const char *fuzz_input_file(const uint8_t *data, size_t size, const char *suffix)
{
    static int fd = -1;
    if (fd < 0) fd = fuzz_input_open(suffix);
    if (ftruncate(fd, 0)) fuzz_input_die("truncate");
    for (size_t done = 0; done < size;) {
        ssize_t w = pwrite(fd, data + done, size - done, (off_t)done);
        if (w <= 0) fuzz_input_die("write");
        done += (size_t)w;
    }
    return fuzz_path;
}

#endif
