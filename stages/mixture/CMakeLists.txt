# mixture: the species table of a bidisperse mixture (the first stage of every study).
gp_add_stage(mixture mixture.c)
target_link_libraries(gpstage_mixture PRIVATE m)
