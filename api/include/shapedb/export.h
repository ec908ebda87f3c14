// What libshapedb exports: the declarations between SHAPEDB_API_BEGIN and SHAPEDB_API_END, which
// are those of the public headers (shapedb/*.h) and of the shard seam (api/shards.h), and nothing
// else. The library is compiled with -fvisibility=hidden, so its engine, storage, index and
// facade internals stay inside it; the tests and benches link the same objects statically.
#pragma once

#if defined(__GNUC__) || defined(__clang__)
#define SHAPEDB_API_BEGIN _Pragma("GCC visibility push(default)")
#define SHAPEDB_API_END _Pragma("GCC visibility pop")
#else
#define SHAPEDB_API_BEGIN
#define SHAPEDB_API_END
#endif
