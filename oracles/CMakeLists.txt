add_subdirectory(cgal)
add_subdirectory(embree)
add_subdirectory(bullet)
add_subdirectory(osmesa)
