#include "cli/main.h"

int main(int argc, char** argv) { return shapedb::cli::Main(argc, argv); }
