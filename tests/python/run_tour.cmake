# Runs examples/python/tour.py on a small procedural set and checks that it exits 0 and
# writes its PNG grid. -DPYTHON=<interpreter> -DSCRIPT=<tour.py> -DOUT=<scratch folder>
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND ${PYTHON} ${SCRIPT} --out ${OUT} --models-per-class 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "tour.py output:\n${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "tour.py failed (${rc})")
endif()
foreach(f query_results.png heatmap.ply)
  if(NOT EXISTS "${OUT}/${f}")
    message(FATAL_ERROR "tour.py did not write ${OUT}/${f}")
  endif()
endforeach()
file(SIZE "${OUT}/query_results.png" size)
if(size LESS 1000)
  message(FATAL_ERROR "${OUT}/query_results.png is only ${size} bytes")
endif()
message(STATUS "tour test passed")
