<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by hand for tests/c_fmu/inertia.c (built with
     -DTRANSLATIONAL). tests/c_fmu/build.py drops the interface not
     built and, for the variant without FMU state, sets canGetAndSetFMUstate="false". -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Mass"
  guid="{22689c83-8aad-4101-ae30-741262e8c820}"
  description="Sliding mass in the Modelica flange convention: m der(v) = f + f_load"
  author="frictioncosim"
  generationTool="frictioncosim tests/c_fmu (hand-written C)"
  variableNamingConvention="structured"
  numberOfEventIndicators="2">

  <ModelExchange modelIdentifier="Mass" canGetAndSetFMUstate="true"
    canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>

  <CoSimulation modelIdentifier="Mass" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"/>

  <UnitDefinitions>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="Modelica.Units.SI.Position">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.Velocity">
      <Real quantity="Velocity" unit="m/s"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.Acceleration">
      <Real quantity="Acceleration" unit="m/s2"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.Force">
      <Real quantity="Force" unit="N"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.Mass">
      <Real quantity="Mass" unit="kg" min="0"/>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events (Model Exchange)"/>
    <Category name="logStatusError" description="Refused calls"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="m" valueReference="0" causality="parameter"
      variability="fixed" description="Mass">
      <Real declaredType="Modelica.Units.SI.Mass" start="1" min="1e-12" max="1e12"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="s_start" valueReference="1" causality="parameter"
      variability="fixed" description="Initial position">
      <Real declaredType="Modelica.Units.SI.Position" start="0"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="v_start" valueReference="2" causality="parameter"
      variability="fixed" description="Initial velocity (0 if locked)">
      <Real declaredType="Modelica.Units.SI.Velocity" start="0"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="f" valueReference="3" causality="input"
      description="Drive force on the mass (flange_a.f)">
      <Real declaredType="Modelica.Units.SI.Force" start="0"/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="f_load" valueReference="4" causality="input"
      description="Load force on the mass (flange_b.f), added to f: a friction force enters with the sign opposing the motion">
      <Real declaredType="Modelica.Units.SI.Force" start="0"/>
    </ScalarVariable>
    <!-- 6 --><ScalarVariable name="s" valueReference="5" causality="output"
      description="Absolute position">
      <Real declaredType="Modelica.Units.SI.Position"/>
    </ScalarVariable>
    <!-- 7 --><ScalarVariable name="v" valueReference="6" causality="output"
      description="Velocity, der(s)">
      <Real declaredType="Modelica.Units.SI.Velocity" derivative="6"/>
    </ScalarVariable>
    <!-- 8 --><ScalarVariable name="a" valueReference="7" causality="output"
      description="Acceleration, der(v) = (f + f_load) / m (0 while locked)">
      <Real declaredType="Modelica.Units.SI.Acceleration" derivative="7"/>
    </ScalarVariable>
    <!-- 9 --><ScalarVariable name="mode" valueReference="0" causality="parameter"
      variability="fixed" description="Co-Simulation integration: 0 exact for inputs held over the step (constant acceleration), 1 one explicit Euler step per communication step">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <!-- 10 --><ScalarVariable name="metres" valueReference="1" causality="output"
      variability="discrete" description="Whole metres of the position, floor(s / 1 m)">
      <Integer/>
    </ScalarVariable>
    <!-- 11 --><ScalarVariable name="locked" valueReference="0" causality="input"
      variability="discrete" description="Held at rest (v = 0, a = 0) while true">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 12 --><ScalarVariable name="held" valueReference="1" causality="output"
      variability="discrete" description="The lock is in effect: from the next communication step (CS), from the event (ME)">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="6" dependencies="6"/>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="4 5 11"/>
      <Unknown index="10" dependencies="6"/>
      <Unknown index="12" dependencies="11"/>
    </Outputs>
    <Derivatives>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="4 5 11"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="6" dependencies="2"/>
      <Unknown index="7" dependencies="3 11"/>
      <Unknown index="8" dependencies="1 4 5 11"/>
      <Unknown index="10" dependencies="2"/>
      <Unknown index="12" dependencies="11"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
