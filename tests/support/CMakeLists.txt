# The allocation guard (STYLE.md "Memory"): links into every test binary.
add_library(aclm_alloc_guard STATIC src/alloc_guard.cc)
target_include_directories(aclm_alloc_guard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aclm_alloc_guard PUBLIC Eigen3::Eigen PRIVATE aclm_warnings)
