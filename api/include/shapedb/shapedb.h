// Umbrella header: the whole public API of shapedb.
#pragma once

#include "shapedb/applications.h"
#include "shapedb/classification.h"
#include "shapedb/database.h"
#include "shapedb/descriptors.h"
#include "shapedb/eval.h"
#include "shapedb/generator.h"
#include "shapedb/mesh.h"
#include "shapedb/options.h"
#include "shapedb/status.h"
#include "shapedb/types.h"
#include "shapedb/version.h"
