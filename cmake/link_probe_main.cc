// Entry point of the link probes (cmake/link_probes.cmake): the probe links
// because every symbol of the layer it carries resolves, not for this code.
int main() { return 0; }
