/* A DynamicLoad plugin for the tests: its parameter string names an
 * archive, which it hands on through the built-in DelayedReadArchive
 * procedural (data: a malloc'ed RtString[1], freed with RiProcFree). */
#include <stdlib.h>
#include <string.h>
#include <ri.h>

RtPointer ConvertParameters(RtString params) { return strdup(params); }

RtVoid Subdivide(RtPointer data, RtFloat detail) {
    (void)detail;
    RtString *args = malloc(sizeof(RtString));
    if (!args) return;
    args[0] = (RtString)data;
    RtBound b = {-1, 1, -1, 1, -1, 1};
    RtColor blue = {0.25f, 0.5f, 1.0f};
    RiColor(blue);
    RiProcedural(args, b, RiProcDelayedReadArchive, RiProcFree);
}

RtVoid Free(RtPointer data) { free(data); }
