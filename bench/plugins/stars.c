/* The DynamicLoad plugin of bench/procedurals.py: "FILE FIRST COUNT" makes
 * the seed frame's three spheres for COUNT stars of FILE (records of 7
 * float32: x y z radius r g b), from star FIRST on. The sizes are
 * computed as the inline RIB's writer does (in double, then float). */
#include <stdio.h>
#include <stdlib.h>
#include <ri.h>

typedef struct {
    char path[1024];
    long first, count;
} Range;

RtPointer ConvertParameters(RtString params) {
    Range *r = calloc(1, sizeof(Range));
    if (r && sscanf(params, "%1023s %ld %ld", r->path, &r->first, &r->count) != 3) {
        free(r);
        r = NULL;
    }
    return r;
}

RtVoid Subdivide(RtPointer data, RtFloat detail) {
    (void)detail;
    Range *r = (Range *)data;
    if (!r) return;
    FILE *f = fopen(r->path, "rb");
    if (!f) return;
    float *s = malloc(sizeof(float) * 7 * (size_t)r->count);
    if (s && fseek(f, r->first * 7 * (long)sizeof(float), SEEK_SET) == 0 &&
        fread(s, sizeof(float) * 7, (size_t)r->count, f) == (size_t)r->count) {
        RtColor one = {1, 1, 1}, half = {0.5f, 0.5f, 0.5f}, glow = {0.02f, 0.02f, 0.03f};
        for (long i = 0; i < r->count; i++) {
            const float *p = s + 7 * i;
            float rad = p[3], r1 = (float)(1.3 * (double)rad), r2 = (float)(25.0 * (double)rad);
            RtColor c = {p[4], p[5], p[6]};
            RiAttributeBegin();
            RiTranslate(p[0], p[1], p[2]);
            RiColor(c);
            RiOpacity(one);
            RiSphere(rad, -rad, rad, 360, RI_NULL);
            RiOpacity(half);
            RiSphere(r1, -r1, r1, 360, RI_NULL);
            RiOpacity(glow);
            RiShadingRate(16);
            RiSphere(r2, -r2, r2, 360, RI_NULL);
            RiAttributeEnd();
        }
    }
    free(s);
    fclose(f);
}

RtVoid Free(RtPointer data) { free(data); }
