// A shared library without the plugin symbols.
extern "C" int not_an_ortholab_function() { return 7; }
