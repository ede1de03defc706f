/* test_docs.c - the README's key reference is the options table: the block
 * between <!-- keys:begin --> and <!-- keys:end --> must equal
 * tp_case_print_keys(markdown) byte for byte (tools/gen-readme-keys
 * regenerates it). */
#include <string.h>

#include "testutil.h"
#include "io/case.h"

static char *slurp(FILE *f, size_t *n)
{
    size_t cap = 1 << 16, len = 0;
    char *b = malloc(cap);
    for (size_t r; b && (r = fread(b + len, 1, cap - len - 1, f)) > 0;) {
        len += r;
        if (len + 1 == cap) b = realloc(b, cap *= 2);
    }
    if (b) b[len] = 0;
    *n = len;
    return b;
}

static void test_readme_keys(void **s)
{
    FILE *f = fopen("README.md", "r");
    assert_non_null(f);
    size_t n;
    char *readme = slurp(f, &n);
    fclose(f);
    const char *b = strstr(readme, "<!-- keys:begin -->\n"), *e = strstr(readme, "<!-- keys:end -->");
    assert_non_null(b);
    assert_non_null(e);
    b += strlen("<!-- keys:begin -->\n");
    FILE *t = tmpfile();
    tp_case_print_keys(t, 1);
    rewind(t);
    size_t m;
    char *table = slurp(t, &m);
    fclose(t);
    if ((size_t)(e - b) != m || memcmp(b, table, m) != 0)
        fail_msg("README.md key reference is out of date: run tools/gen-readme-keys");
    free(readme);
    free(table);
}

int main(void)
{
    const struct CMUnitTest t[] = { cmocka_unit_test(test_readme_keys) };
    return cmocka_run_group_tests(t, NULL, NULL);
}
