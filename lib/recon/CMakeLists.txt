add_library(adfield_recon STATIC reconstruction.cpp)
add_library(adfield::recon ALIAS adfield_recon)
target_link_libraries(adfield_recon PUBLIC adfield::estimation adfield::field)
