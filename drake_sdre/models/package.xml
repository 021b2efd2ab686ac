<?xml version="1.0"?>
<!-- The drake-sdre models as a Drake package: package://drake_sdre/<file> resolves here once
     drake_sdre.model.model_files.add_model_package(parser) has registered it. -->
<package format="2">
  <name>drake_sdre</name>
  <version>0.1.0</version>
  <description>The models of drake-sdre: the 3-DoF spherical arm, the VP rotor pendulum (hanging and inverted), a 7-DoF arm.</description>
  <maintainer email="drake-sdre@example.org">drake-sdre</maintainer>
  <license>BSD-3-Clause</license>
</package>
