/*
 * gp_canon_json.h: canonical JSON, the encoding task keys hash and the store keeps payloads in.
 * Shared by the pipeline front end (key pre-images) and the store (payload text, pre-image
 * comparison), so both write exactly the same bytes for the same value.
 */
#ifndef GP_CANON_JSON_H
#define GP_CANON_JSON_H

#include <jansson.h>
#include <stddef.h>

/*
 * Encode v canonically: object keys sorted (bytewise), no whitespace, integers as integers,
 * reals in the shortest of %.15g/%.16g/%.17g that reads back exactly, always with '.' or 'e'
 * ("2.0", "-0.0", "1e-300"), strings with JSON escapes (", \, control characters; other bytes
 * as is). Non-finite reals cannot occur (jansson refuses them). Returns a malloc'd string the
 * caller frees, or NULL when out of memory. Thread-safe.
 */
char *gp_canon_json(const json_t *v);
/* The shortest round-trip text of a double, as used above, into buf (at least 32 bytes). */
void gp_canon_double(double x, char *buf, size_t size);

#endif /* GP_CANON_JSON_H */
