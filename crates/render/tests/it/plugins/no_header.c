/* A library with the three functions but not built with lichtspiel's ri.h. */
void *ConvertParameters(char *p) { return p; }
void Subdivide(void *data, float detail) { (void)data; (void)detail; }
void Free(void *data) { (void)data; }
