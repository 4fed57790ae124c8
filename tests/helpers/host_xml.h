/* What the two plain C hosts (native_host.c for FMI 2.0, native_host3.c for FMI 3.0) share: a
   symbol of a loaded binary, and the attributes of modelDescription.xml found by a variable's name.
   Enough for our own FMUs' descriptions (one element per line, attributes in double quotes); not
   an XML parser. */
#ifndef HOST_XML_H
#define HOST_XML_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the binaries/ folders of the platform the host is compiled for (a cross-compiled host loads its own
   platform's binaries): FMI 3.0's platform tuple, and FMI 2.0's name, the standard's linux64 for x86_64
   and FMI 2.0.4's platform tuple for the others */
#if defined(__aarch64__)
#define HOST_FMI3_FOLDER "aarch64-linux"
#define HOST_FMI2_FOLDER "aarch64-linux"
#else
#define HOST_FMI3_FOLDER "x86_64-linux"
#define HOST_FMI2_FOLDER "linux64"
#endif

static void *symbol_of(void *library, const char *name)
{
    void *p = dlsym(library, name);
    if (p == NULL) {
        fprintf(stderr, "missing %s: %s\n", name, dlerror());
        exit(2);
    }
    return p;
}

/* the element that has name="<name>" (or the root if name is NULL) */
static const char *element(const char *xml, const char *name)
{
    char key[256];
    const char *at;
    if (name == NULL)
        return strstr(xml, "<fmiModelDescription");
    snprintf(key, sizeof key, " name=\"%s\"", name);
    if ((at = strstr(xml, key)) == NULL)
        return NULL;
    while (at > xml && *at != '<')
        at--;
    return at;
}

/* the attribute ``attr`` of that element */
static int attribute(const char *xml, const char *name, const char *attr, char *out, size_t n)
{
    const char *at = element(xml, name), *p, *end, *close;
    char key[256];
    if (at == NULL || (close = strchr(at, '>')) == NULL)
        return 0;
    snprintf(key, sizeof key, " %s=\"", attr);
    if ((p = strstr(at, key)) == NULL || p > close || (end = strchr(p + strlen(key), '"')) == NULL)
        return 0;
    p += strlen(key);
    snprintf(out, n, "%.*s", (int)(end - p), p);
    return 1;
}

#endif
