<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by hand for tests/c_fmu/stair.c (Co-Simulation and Model Exchange).
     tests/c_fmu/build.py removes the interface not built and, for the variant without FMU
     state, sets canGetAndSetFMUstate="false". -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Stair"
  guid="{6c1f2b0e-3f61-4f0c-9d1e-0b7f3a5e2c48}"
  description="A counter that goes up by one every second and ends the simulation at t_end; its Real copy y turns NaN from t_nan on"
  author="frictioncosim"
  generationTool="frictioncosim tests/c_fmu (hand-written C)"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <ModelExchange modelIdentifier="Stair" canGetAndSetFMUstate="true"
    canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>

  <CoSimulation modelIdentifier="Stair" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"/>

  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events"/>
    <Category name="logStatusError" description="Refused calls"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.2"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="t_end" valueReference="0" causality="parameter"
      variability="fixed" description="Time at which the FMU ends the simulation">
      <Real unit="s" start="9" min="0" max="1e300"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="t_nan" valueReference="1" causality="parameter"
      variability="fixed" description="Time from which y is NaN (the model diverges without refusing its step)">
      <Real unit="s" start="1e300" min="0" max="1e300"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="y" valueReference="2" causality="output"
      variability="discrete" description="The counter as a Real, NaN from t_nan on">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="counter" valueReference="0" causality="output"
      variability="discrete" description="Whole seconds elapsed, floor(t / 1 s)">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="4" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
