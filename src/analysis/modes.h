/* modes.h - the character of a displacement field on the tube (a critical
 * eigenmode, or the difference between two states): where it lives along
 * the tube, how far it extends around the cross-section, and its dominant
 * axial wavelength on the compressed side.
 *
 * With u_v the radial component of the field at body vertex v (along the
 * reference direction (cos phi0, sin phi0, 0)) and z_v its reference axial
 * position:
 *  - location: z_c = sum z u^2 / sum u^2 and the RMS width about it, both
 *    as fractions of L0;
 *  - angular extent: the RMS of u over rings in each of nper angular
 *    columns a(phi); the extent is the half-width in degrees, measured from
 *    the column of largest a, of the contiguous range where a >= a_max / 2
 *    (180 = the whole circumference);
 *  - wavelength: u along the innermost generator line (per ring, the vertex
 *    whose angle is nearest phi_peak, the angle of largest a), analysed by
 *    tp_wrinkle_analyze over the rings between 5% and 95% of L0.
 * Errors: TP_ERR_INPUT for a mesh without rings; TP_ERR_NUMERIC for a zero
 * or non-finite field.
 */
#ifndef TP_MODES_H
#define TP_MODES_H

#include "mesh/mesh.h"

typedef struct tp_mode_char {
    double z_center, z_width;  /* fractions of L0 */
    double phi_peak_deg;       /* angle of largest radial amplitude (-90 = compressed side) */
    double extent_deg;         /* half-width of the half-amplitude range */
    double lambda;             /* dominant axial wavelength / R0 (0: none found) */
    double wavenumber;         /* 2 pi / lambda (0: none) */
    int multi;                 /* a second spectral peak qualifies */
} tp_mode_char;

int tp_mode_character(const tp_mesh *m, const double *u, tp_mode_char *out);

#endif
