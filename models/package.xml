<?xml version="1.0"?>
<package format="2">
  <name>pa10</name>
  <version>0.1.0</version>
  <description>Mitsubishi PA10-7C model for pa10drake.</description>
  <maintainer email="pa10drake@example.invalid">pa10drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
