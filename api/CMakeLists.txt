target_sources(shapedb PRIVATE
  database.cc
  database_descriptors.cc
  database_distinction.cc
  database_eval.cc
  database_maintenance.cc
  eval.cc
  database_import.cc
  database_pds.cc
  database_query.cc
  status.cc
)
