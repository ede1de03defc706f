/* output.h - the run directory's data files: VTU states (written and read
 * back) and append-only CSV tables.
 *
 * VTU (vtu.c): ParaView's XML UnstructuredGrid, ASCII. Floats are printed
 * with %.17g, which strtod turns back into the identical double, so a state
 * written here and read back is bit-for-bit the state that was written: a run
 * can be recomputed from its files alone. Every file carries, besides the
 * caller's fields, the point arrays "lid" (vert_lid), "ring", "phi0" and the
 * cell array "lid" (tri_lid), plus dataset FieldData with the mesh's scalar
 * metadata (R0, L0, edge_mean, hoop_dz, nring, nper, align). Those names are
 * therefore reserved for point fields.
 *
 * CSV (csv.c): one header line, one row per call, each row flushed to the
 * kernel before the call returns so that a killed run keeps every finished
 * row. Values are printed with %.17g. A table may have one leading string
 * column (e.g. the branch label); labels and column names may not contain
 * commas, quotes or line breaks (no quoting is ever needed).
 *
 * Neither writer ever writes a non-finite number: the call fails with
 * TP_ERR_NUMERIC and a message naming the file and the array or column, and
 * nothing of the offending state or row reaches the file. Both assume the
 * "C" numeric locale (decimal point '.'), the default of a C program.
 */
#ifndef TP_OUTPUT_H
#define TP_OUTPUT_H

#include "mesh/mesh.h"

/* ---- VTU ---------------------------------------------------------------- */

typedef struct tp_vtu_field {
    const char *name;      /* letters, digits, '_', '-', '.', ' ' only */
    int ncomp;             /* 1 or 3 */
    const double *values;  /* ncomp * nv, per point */
} tp_vtu_field;

/* Writes the mesh's triangles at positions x (3 nv) with the given point
 * fields to path, atomically (path.tmp then rename). TP_ERR_NUMERIC for a
 * non-finite coordinate or field value, TP_ERR_INPUT for a bad field
 * description, TP_ERR_IO for file errors. */
int tp_vtu_write(const char *path, const tp_mesh *m, const double *x,
                 const tp_vtu_field *fields, int nfields);

/* Reads the Points of a file written by tp_vtu_write into x (3 nv_expected).
 * TP_ERR_IO if the file cannot be read; TP_ERR_INPUT if it is not in our
 * format, has another point count, a malformed or missing number, or is
 * truncated; TP_ERR_NUMERIC for a non-finite value. x is unspecified on
 * failure. */
int tp_vtu_read_points(const char *path, int nv_expected, double *x);

/* Rebuilds a mesh from a file written by tp_vtu_write: x0 = Points, tri =
 * cells, tri_lid / vert_lid / ring / phi0 from their arrays (phi0, if the
 * file has none, as tp_mesh_build_topology derives it: atan2(y, x)), scalar
 * metadata (R0, L0, edge_mean, hoop_dz, nring, nper, align) from FieldData,
 * then tp_mesh_build_topology. *m is NULL on failure. */
int tp_vtu_read_mesh(const char *path, tp_mesh **m);

/* ---- CSV ---------------------------------------------------------------- */

typedef struct tp_csv tp_csv;

/* Opens a table of ncols numeric columns. append = 0 creates (or truncates)
 * the file and writes the header; append = 1 requires the file to exist with
 * exactly this header and complete rows, and adds rows after them. NULL on
 * failure, with the error recorded. */
tp_csv *tp_csv_open(const char *path, int ncols, const char *const *names, int append);
/* The same with one leading string column named label_name (NULL: none). */
tp_csv *tp_csv_open_labelled(const char *path, const char *label_name, int ncols,
                             const char *const *names, int append);
/* Appends one row of ncols values (a table without a label column). */
int tp_csv_row(tp_csv *c, const double *vals);
/* Appends one row; label must be given exactly when the table has a label
 * column. */
int tp_csv_row_mixed(tp_csv *c, const char *label, const double *vals);
/* Rows written through this handle (not counting rows already in an appended
 * file). */
long tp_csv_nrows(const tp_csv *c);
/* fsyncs and closes; *c becomes NULL. TP_OK or TP_ERR_IO. */
int tp_csv_close(tp_csv **c);

#endif
