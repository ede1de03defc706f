/* checkpoint.h - checkpoints of a bending run, and what a resumed run needs.
 *
 * After every accepted continuation point the run writes, each atomically
 * (temporary file, fsync, rename), first checkpoint.N.bin (the state x, the
 * tangent and the eigen warm start, 3 nv doubles each) into the slot N of
 * the two that the current checkpoint.json does not name, and then
 * checkpoint.json (the scalars of the continuation and of the scene, the
 * rows and events written so far, the slot and checksum of its .bin, what
 * the factorizations remember, "factor_memory" (linalg.h, tp_hess_memory:
 * the coordinate lifts kept and the fallback flags), and a copy of the
 * summary built so far). A run killed at any moment, even
 * between the two writes, leaves a consistent pair: the .json only ever
 * names a complete .bin, which the next checkpoint does not overwrite.
 * Before the .bin, checkpoint.json is copied to checkpoint.prev.json
 * (atomically, as every file here): the previous pair, whose
 * .bin is the one slot the new state does not touch, stays whole until
 * the next checkpoint, and `tubepath run --resume DIR --previous` resumes
 * from it (a kill between the copy and the new .json leaves the two
 * names on the same checkpoint: --previous then repeats the last step
 * from there).
 * `tubepath run --resume DIR` reads the case from DIR/case.json, the pair,
 * truncates branch.csv and events.json to what the checkpoint had seen, and
 * continues; since every computation is deterministic and the
 * factorizations start from the memory the checkpoint kept, the resumed
 * rows are those of an uninterrupted run (bit for bit in tests/
 * test_resume.c, which holds them to 1e-10; before the memory was kept, a
 * step across an instability took other factorization paths, and a
 * corrector iteration more or less). A signal during
 * a continuation step, an event's location or a branch switch stops it
 * there (bend.c): the checkpoint is then the one before the step or the
 * event's row, and the resume repeats it.
 *
 * Failure modes: a missing, truncated or mismatched file is TP_ERR_INPUT
 * with the file named; I/O errors TP_ERR_IO. The readers (resume_read.c,
 * fuzzed by fuzz/fuzz_ckpt.c) change none of their outputs on error.
 */
#ifndef TP_CHECKPOINT_H
#define TP_CHECKPOINT_H

#include "run/run.h"

typedef struct tp_ckpt {
    int step, branch, nevent, nfirst;
    long nrows;               /* rows of branch.csv covered */
    char label[32];
    double lam, tl, w, ds;    /* continuation state (cont.h, tp_cont_snapshot) */
    double ds_cap;            /* the step control's memory ("ds_cap", absent in older
                                 checkpoints: 0, none) */
    double last_lambda;       /* the wrinkled branch's last wavelength (classification) */
    double R_p, L_p, p;       /* pressurized radius, length and the pressure */
    unsigned terms;           /* the model's active terms (hands on) */
    tp_hess_memory hm;        /* the factorizations' memory (linalg.h; "factor_memory",
                                 absent in older checkpoints: none) */
} tp_ckpt;

int tp_ckpt_write(tp_run *r, const tp_ckpt *ck, const double *x, const double *tx, const double *warm);
/* Reads the pair; *summary receives the saved summary (a cJSON object the
 * caller owns). Accepts only a pair whose scalars mean what they say
 * (counters integers >= 0, R_p, L_p, w, ds > 0, terms a mask of the model's
 * terms, a label of [A-Za-z0-9_.-]) and whose 9 nv doubles are all finite;
 * nv < 1 is TP_ERR_INTERNAL. */
/* FNV-1a over the three arrays of checkpoint.bin (nbytes each): ties a
 * .bin to its .json (resume_read.c; the writer uses it too). */
unsigned long long tp_ckpt_hash(const void *const part[3], size_t nbytes);
int tp_ckpt_read(const char *dir, int nv, tp_ckpt *ck, double *x, double *tx, double *warm, void **summary);
/* The whole file, NUL-terminated (the terminator is not counted in *len);
 * NULL with the error set (TP_ERR_INPUT when it cannot be opened). */
char *tp_ckpt_slurp(const char *path, size_t *len);
/* The checkpoint before the last (above), the file --resume --previous reads. */
#define TP_CKPT_PREV "checkpoint.prev.json"
/* The same from DIR/json (TP_CKPT_PREV for --resume --previous). */
int tp_ckpt_read_from(const char *dir, const char *json, int nv, tp_ckpt *ck, double *x, double *tx, double *warm,
                      void **summary);
/* Writes DIR/case.json (every key of c) at the start of a run, and reads
 * it back for a resume: defaults, then every key as a --set assignment,
 * committed to *c only when all of them were accepted. */
int tp_case_json_write(tp_run *r, const tp_case *c);
/* A resume whose checkpoint was read: the keys its --set changed (r->cs
 * against r->resumed_from) are logged, appended to summary.json's "resumes"
 * history (the saved summary's entries first) as {step, theta_deg, set,
 * was}, and case.json is rewritten with them, so that a later resume starts
 * from the case as last run. Nothing changed: case.json stays as it was. */
int tp_case_json_resumed(tp_run *r, int step, double theta_deg, const void *saved_summary);
int tp_case_json_read(const char *dir, tp_case *c);
/* Keeps the header and the first nrows rows of a CSV file (atomically): the
 * bytes up to and including its (nrows + 1)-th newline. A file with fewer
 * lines is TP_ERR_INPUT and stays as it was. */
int tp_csv_truncate(const char *path, long nrows);
/* The first nevent entries of the events file at path (a JSON array of
 * objects, each with a numeric "id" equal to its position + 1 and a string
 * "kind"), as a new cJSON array in *events (caller owns). TP_ERR_INPUT naming
 * the file when it is missing, not such an array, or holds fewer entries;
 * *events is untouched on error. */
int tp_events_read(const char *path, int nevent, void **events);

/* Set by SIGINT / SIGTERM; the bending loop stops cleanly after its row, or
 * inside a step, a location (tp_cont_opts.stop) or a branch switch (the
 * relaxations poll it through tp_solve_opts.stop). */
extern volatile int tp_stop_signal;
void tp_install_signal_handlers(void);

#endif
