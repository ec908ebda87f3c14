// A program that uses only the installed public headers and library.
#include <cstdio>

#include <shapedb/shapedb.h>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  shapedb::Result<std::unique_ptr<shapedb::Database>> db = shapedb::Database::Open(argv[1]);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 1;
  }
  shapedb::Result<shapedb::Mesh> mug = shapedb::GenerateShape("mug", 1);
  if (!mug.ok()) return 1;
  shapedb::Result<shapedb::MeshId> id = (*db)->Insert(*mug, {.name = "mug1", .class_name = "mug", .create_class = true});
  if (!id.ok()) {
    std::fprintf(stderr, "%s\n", id.status().ToString().c_str());
    return 1;
  }
  shapedb::Result<shapedb::MeshInfo> info = (*db)->Get(*id);
  if (!info.ok() || info->name != "mug1" || !(*db)->Check().ok()) return 1;
  std::printf("shapedb %s: stored %s with area %.3f\n", shapedb::Version(), info->name.c_str(), info->stats.area);
  return 0;
}
