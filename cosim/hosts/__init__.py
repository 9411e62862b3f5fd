"""Other masters and hosts run on the packages this project exports: libcosim
(``libcosim_parity``), Ecos (``ecos_host``) and other projects' packages
(``foreign_packages``)."""
