<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by hand for tests/c_fmu/endstop.c (Model Exchange only). tests/c_fmu/build.py
     sets canGetAndSetFMUstate="false" for the variant without FMU state. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="EndStop"
  guid="{70ebe8ec-1d67-42f2-91e4-38dfd627e92f}"
  description="Mass against an end stop: m der(v) = f + F_step (t >= t_step), impacts reverse v scaled by e"
  author="frictioncosim"
  generationTool="frictioncosim tests/c_fmu (hand-written C)"
  variableNamingConvention="structured"
  numberOfEventIndicators="1">

  <ModelExchange modelIdentifier="EndStop" canGetAndSetFMUstate="true"
    canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>

  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="Modelica.Units.SI.Position">
      <Real quantity="Length" unit="m"/>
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
    <SimpleType name="Modelica.Units.SI.Time">
      <Real quantity="Time" unit="s"/>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events"/>
    <Category name="logStatusError" description="Refused calls"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.001"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="m" valueReference="0" causality="parameter"
      variability="fixed" description="Mass">
      <Real declaredType="Modelica.Units.SI.Mass" start="1" min="1e-12" max="1e12"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="s_max" valueReference="1" causality="parameter"
      variability="fixed" description="Position of the end stop">
      <Real declaredType="Modelica.Units.SI.Position" start="0.1"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="e" valueReference="2" causality="parameter"
      variability="fixed" description="Coefficient of restitution of the stop">
      <Real unit="1" start="0.5" min="0" max="1"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="s_start" valueReference="3" causality="parameter"
      variability="fixed" description="Initial position (at most s_max)">
      <Real declaredType="Modelica.Units.SI.Position" start="0"/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="v_start" valueReference="4" causality="parameter"
      variability="fixed" description="Initial velocity">
      <Real declaredType="Modelica.Units.SI.Velocity" start="0"/>
    </ScalarVariable>
    <!-- 6 --><ScalarVariable name="F_step" valueReference="5" causality="parameter"
      variability="fixed" description="Force applied from t_step on">
      <Real declaredType="Modelica.Units.SI.Force" start="2"/>
    </ScalarVariable>
    <!-- 7 --><ScalarVariable name="t_step" valueReference="6" causality="parameter"
      variability="fixed" description="Time of the force step (a time event)">
      <Real declaredType="Modelica.Units.SI.Time" start="0.5"/>
    </ScalarVariable>
    <!-- 8 --><ScalarVariable name="v_min" valueReference="7" causality="parameter"
      variability="fixed" description="Rebound speed at or below which the mass stays at the stop">
      <Real declaredType="Modelica.Units.SI.Velocity" start="0.001" min="0"/>
    </ScalarVariable>
    <!-- 9 --><ScalarVariable name="f" valueReference="8" causality="input"
      description="External force, added to the force step">
      <Real declaredType="Modelica.Units.SI.Force" start="0"/>
    </ScalarVariable>
    <!-- 10 --><ScalarVariable name="s" valueReference="9" causality="output"
      description="Position">
      <Real declaredType="Modelica.Units.SI.Position"/>
    </ScalarVariable>
    <!-- 11 --><ScalarVariable name="v" valueReference="10" causality="output"
      description="Velocity, der(s)">
      <Real declaredType="Modelica.Units.SI.Velocity" derivative="10"/>
    </ScalarVariable>
    <!-- 12 --><ScalarVariable name="a" valueReference="11" causality="output"
      description="Acceleration, der(v) (0 while resting at the stop)">
      <Real declaredType="Modelica.Units.SI.Acceleration" derivative="11"/>
    </ScalarVariable>
    <!-- 13 --><ScalarVariable name="impacts" valueReference="0" causality="output"
      variability="discrete" description="Number of impacts on the stop">
      <Integer/>
    </ScalarVariable>
    <!-- 14 --><ScalarVariable name="contact" valueReference="0" causality="output"
      variability="discrete" description="Resting at the stop">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="10" dependencies="10"/>
      <Unknown index="11" dependencies="11"/>
      <Unknown index="12" dependencies="9"/>
      <Unknown index="13" dependencies="10 11"/>
      <Unknown index="14" dependencies="9 10 11"/>
    </Outputs>
    <Derivatives>
      <Unknown index="11" dependencies="11"/>
      <Unknown index="12" dependencies="9"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="10" dependencies="4"/>
      <Unknown index="11" dependencies="5"/>
      <Unknown index="12" dependencies="1 6 7 9"/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
