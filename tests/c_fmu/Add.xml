<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by hand for tests/c_fmu/add.c (Co-Simulation only). tests/c_fmu/build.py sets
     canGetAndSetFMUstate="false" for the variant without FMU state. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Add"
  guid="{d3a0f9f1-26dd-4cc6-a65a-14281b7480fe}"
  description="Output the sum of the two inputs, each times its gain: y = k1 u1 + k2 u2 (as Modelica.Blocks.Math.Add)"
  author="frictioncosim"
  generationTool="frictioncosim tests/c_fmu (hand-written C)"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation modelIdentifier="Add" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"/>

  <LogCategories>
    <Category name="logEvents" description="Events"/>
    <Category name="logStatusError" description="Refused calls"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="k1" valueReference="0" causality="parameter"
      variability="fixed" description="Gain of input u1">
      <Real start="1" min="-1e12" max="1e12"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="k2" valueReference="1" causality="parameter"
      variability="fixed" description="Gain of input u2">
      <Real start="1" min="-1e12" max="1e12"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="u1" valueReference="2" causality="input"
      description="First input">
      <Real start="0"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="u2" valueReference="3" causality="input"
      description="Second input">
      <Real start="0"/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="y" valueReference="4" causality="output"
      description="k1 u1 + k2 u2">
      <Real/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="3 4"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="1 2 3 4"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
