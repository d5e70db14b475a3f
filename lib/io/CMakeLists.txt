add_library(adfield_io STATIC h5.cpp h5_read.cpp field_file.cpp budget.cpp)
add_library(adfield::io ALIAS adfield_io)
target_link_libraries(adfield_io PUBLIC adfield::common adfield::field HDF5::HDF5)
