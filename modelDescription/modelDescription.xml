<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="teleglove" guid="6dbdbbfa-7c54-ed70-d28c-56b0be810f3d" description="Copies an operator&apos;s hands onto a robot: data-glove and VR-tracker samples in, commanded joint positions and velocities of a 7-DOF arm and a five-finger hand out (Petrenko et al.)." author="teleglove developers" version="0.1.0" license="MIT OR Apache-2.0" generationTool="teleglove-fmu 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="teleglove" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="ms" factor="1000"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="uT">
      <BaseUnit kg="1" s="-2" A="-1" factor="0.000001"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Angle">
      <Real quantity="Angle" unit="rad" displayUnit="deg"/>
    </SimpleType>
    <SimpleType name="AngularVelocity">
      <Real quantity="AngularVelocity" unit="rad/s" displayUnit="deg/s"/>
    </SimpleType>
    <SimpleType name="Length">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </SimpleType>
    <SimpleType name="Acceleration">
      <Real quantity="Acceleration" unit="m/s2"/>
    </SimpleType>
    <SimpleType name="MagneticField">
      <Real quantity="MagneticFluxDensity" unit="uT"/>
    </SimpleType>
    <SimpleType name="QuaternionComponent">
      <Real quantity="Dimensionless" unit="1" min="-1" max="1"/>
    </SimpleType>
    <SimpleType name="HandLength">
      <Real quantity="Length" unit="m" displayUnit="mm" min="0.1" max="0.3"/>
    </SimpleType>
    <SimpleType name="ControlPeriod">
      <Real quantity="Time" unit="s" displayUnit="ms" min="0.0001" max="0.1"/>
    </SimpleType>
    <SimpleType name="Scale">
      <Real quantity="Dimensionless" unit="1" min="0.1" max="10"/>
    </SimpleType>
    <SimpleType name="LimitFraction">
      <Real quantity="Dimensionless" unit="1" min="0.01" max="1"/>
    </SimpleType>
    <SimpleType name="Time">
      <Real quantity="Time" unit="s"/>
    </SimpleType>
    <SimpleType name="InputPeriod">
      <Real quantity="Time" unit="s" displayUnit="ms" min="0.0001" max="10"/>
    </SimpleType>
    <SimpleType name="CalibrationDuration">
      <Real quantity="Time" unit="s" displayUnit="ms" min="0" max="10"/>
    </SimpleType>
    <SimpleType name="ArmLength">
      <Real quantity="Length" unit="m" displayUnit="mm" min="0.2" max="1.5"/>
    </SimpleType>
    <SimpleType name="AdcCounts">
      <Real min="0" max="1023"/>
    </SimpleType>
    <SimpleType name="AdcReading">
      <Integer min="0" max="1023"/>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Lifecycle events: instantiation, initialization, parameters applied, state restored."/>
    <Category name="logStatusWarning" description="Calls that returned fmi2Warning: rejected glove frames or tracker poses."/>
    <Category name="logStatusDiscard" description="Calls that returned fmi2Discard: non-finite or out-of-range input values."/>
    <Category name="logStatusError" description="Calls that returned fmi2Error: illegal call sequences, bad arguments, invalid parameters."/>
    <Category name="logStatusFatal" description="Calls that returned fmi2Fatal."/>
    <Category name="logAll" description="Every FMI call with its arguments."/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="5" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" description="Simulation time, s." causality="independent" variability="continuous">
      <Real declaredType="Time"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.gyr[1]" valueReference="1" description="Inertial glove: angular rate of the IMU on the back of the hand about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.gyr[2]" valueReference="2" description="Inertial glove: angular rate of the IMU on the back of the hand about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.gyr[3]" valueReference="3" description="Inertial glove: angular rate of the IMU on the back of the hand about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.acc[1]" valueReference="4" description="Inertial glove: specific force (gravity and motion) of the IMU on the back of the hand along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.acc[2]" valueReference="5" description="Inertial glove: specific force (gravity and motion) of the IMU on the back of the hand along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.acc[3]" valueReference="6" description="Inertial glove: specific force (gravity and motion) of the IMU on the back of the hand along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.mag[1]" valueReference="7" description="Inertial glove: magnetic field at the IMU on the back of the hand along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.mag[2]" valueReference="8" description="Inertial glove: magnetic field at the IMU on the back of the hand along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.mag[3]" valueReference="9" description="Inertial glove: magnetic field at the IMU on the back of the hand along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.hand.valid" valueReference="0" description="Inertial glove: whether the IMU on the back of the hand delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.gyr[1]" valueReference="10" description="Inertial glove: angular rate of the IMU on the thumb&apos;s metacarpal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.gyr[2]" valueReference="11" description="Inertial glove: angular rate of the IMU on the thumb&apos;s metacarpal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.gyr[3]" valueReference="12" description="Inertial glove: angular rate of the IMU on the thumb&apos;s metacarpal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.acc[1]" valueReference="13" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s metacarpal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.acc[2]" valueReference="14" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s metacarpal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.acc[3]" valueReference="15" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s metacarpal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.mag[1]" valueReference="16" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s metacarpal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.mag[2]" valueReference="17" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s metacarpal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.mag[3]" valueReference="18" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s metacarpal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.metacarpal.valid" valueReference="1" description="Inertial glove: whether the IMU on the thumb&apos;s metacarpal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.gyr[1]" valueReference="19" description="Inertial glove: angular rate of the IMU on the thumb&apos;s proximal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.gyr[2]" valueReference="20" description="Inertial glove: angular rate of the IMU on the thumb&apos;s proximal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.gyr[3]" valueReference="21" description="Inertial glove: angular rate of the IMU on the thumb&apos;s proximal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.acc[1]" valueReference="22" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s proximal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.acc[2]" valueReference="23" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s proximal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.acc[3]" valueReference="24" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s proximal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.mag[1]" valueReference="25" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s proximal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.mag[2]" valueReference="26" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s proximal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.mag[3]" valueReference="27" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s proximal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.proximal.valid" valueReference="2" description="Inertial glove: whether the IMU on the thumb&apos;s proximal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.gyr[1]" valueReference="28" description="Inertial glove: angular rate of the IMU on the thumb&apos;s distal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.gyr[2]" valueReference="29" description="Inertial glove: angular rate of the IMU on the thumb&apos;s distal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.gyr[3]" valueReference="30" description="Inertial glove: angular rate of the IMU on the thumb&apos;s distal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.acc[1]" valueReference="31" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s distal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.acc[2]" valueReference="32" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s distal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.acc[3]" valueReference="33" description="Inertial glove: specific force (gravity and motion) of the IMU on the thumb&apos;s distal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.mag[1]" valueReference="34" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s distal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.mag[2]" valueReference="35" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s distal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.mag[3]" valueReference="36" description="Inertial glove: magnetic field at the IMU on the thumb&apos;s distal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.thumb.distal.valid" valueReference="3" description="Inertial glove: whether the IMU on the thumb&apos;s distal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.gyr[1]" valueReference="37" description="Inertial glove: angular rate of the IMU on the index&apos;s proximal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.gyr[2]" valueReference="38" description="Inertial glove: angular rate of the IMU on the index&apos;s proximal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.gyr[3]" valueReference="39" description="Inertial glove: angular rate of the IMU on the index&apos;s proximal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.acc[1]" valueReference="40" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s proximal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.acc[2]" valueReference="41" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s proximal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.acc[3]" valueReference="42" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s proximal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.mag[1]" valueReference="43" description="Inertial glove: magnetic field at the IMU on the index&apos;s proximal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.mag[2]" valueReference="44" description="Inertial glove: magnetic field at the IMU on the index&apos;s proximal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.mag[3]" valueReference="45" description="Inertial glove: magnetic field at the IMU on the index&apos;s proximal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.proximal.valid" valueReference="4" description="Inertial glove: whether the IMU on the index&apos;s proximal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.gyr[1]" valueReference="46" description="Inertial glove: angular rate of the IMU on the index&apos;s middle segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.gyr[2]" valueReference="47" description="Inertial glove: angular rate of the IMU on the index&apos;s middle segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.gyr[3]" valueReference="48" description="Inertial glove: angular rate of the IMU on the index&apos;s middle segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.acc[1]" valueReference="49" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s middle segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.acc[2]" valueReference="50" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s middle segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.acc[3]" valueReference="51" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s middle segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.mag[1]" valueReference="52" description="Inertial glove: magnetic field at the IMU on the index&apos;s middle segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.mag[2]" valueReference="53" description="Inertial glove: magnetic field at the IMU on the index&apos;s middle segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.mag[3]" valueReference="54" description="Inertial glove: magnetic field at the IMU on the index&apos;s middle segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.middle.valid" valueReference="5" description="Inertial glove: whether the IMU on the index&apos;s middle segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.gyr[1]" valueReference="55" description="Inertial glove: angular rate of the IMU on the index&apos;s distal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.gyr[2]" valueReference="56" description="Inertial glove: angular rate of the IMU on the index&apos;s distal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.gyr[3]" valueReference="57" description="Inertial glove: angular rate of the IMU on the index&apos;s distal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.acc[1]" valueReference="58" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s distal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.acc[2]" valueReference="59" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s distal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.acc[3]" valueReference="60" description="Inertial glove: specific force (gravity and motion) of the IMU on the index&apos;s distal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.mag[1]" valueReference="61" description="Inertial glove: magnetic field at the IMU on the index&apos;s distal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.mag[2]" valueReference="62" description="Inertial glove: magnetic field at the IMU on the index&apos;s distal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.mag[3]" valueReference="63" description="Inertial glove: magnetic field at the IMU on the index&apos;s distal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.index.distal.valid" valueReference="6" description="Inertial glove: whether the IMU on the index&apos;s distal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.gyr[1]" valueReference="64" description="Inertial glove: angular rate of the IMU on the middle&apos;s proximal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.gyr[2]" valueReference="65" description="Inertial glove: angular rate of the IMU on the middle&apos;s proximal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.gyr[3]" valueReference="66" description="Inertial glove: angular rate of the IMU on the middle&apos;s proximal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.acc[1]" valueReference="67" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s proximal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.acc[2]" valueReference="68" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s proximal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.acc[3]" valueReference="69" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s proximal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.mag[1]" valueReference="70" description="Inertial glove: magnetic field at the IMU on the middle&apos;s proximal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.mag[2]" valueReference="71" description="Inertial glove: magnetic field at the IMU on the middle&apos;s proximal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.mag[3]" valueReference="72" description="Inertial glove: magnetic field at the IMU on the middle&apos;s proximal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.proximal.valid" valueReference="7" description="Inertial glove: whether the IMU on the middle&apos;s proximal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.gyr[1]" valueReference="73" description="Inertial glove: angular rate of the IMU on the middle&apos;s middle segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.gyr[2]" valueReference="74" description="Inertial glove: angular rate of the IMU on the middle&apos;s middle segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.gyr[3]" valueReference="75" description="Inertial glove: angular rate of the IMU on the middle&apos;s middle segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.acc[1]" valueReference="76" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s middle segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.acc[2]" valueReference="77" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s middle segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.acc[3]" valueReference="78" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s middle segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.mag[1]" valueReference="79" description="Inertial glove: magnetic field at the IMU on the middle&apos;s middle segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.mag[2]" valueReference="80" description="Inertial glove: magnetic field at the IMU on the middle&apos;s middle segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.mag[3]" valueReference="81" description="Inertial glove: magnetic field at the IMU on the middle&apos;s middle segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.middle.valid" valueReference="8" description="Inertial glove: whether the IMU on the middle&apos;s middle segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.gyr[1]" valueReference="82" description="Inertial glove: angular rate of the IMU on the middle&apos;s distal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.gyr[2]" valueReference="83" description="Inertial glove: angular rate of the IMU on the middle&apos;s distal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.gyr[3]" valueReference="84" description="Inertial glove: angular rate of the IMU on the middle&apos;s distal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.acc[1]" valueReference="85" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s distal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.acc[2]" valueReference="86" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s distal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.acc[3]" valueReference="87" description="Inertial glove: specific force (gravity and motion) of the IMU on the middle&apos;s distal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.mag[1]" valueReference="88" description="Inertial glove: magnetic field at the IMU on the middle&apos;s distal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.mag[2]" valueReference="89" description="Inertial glove: magnetic field at the IMU on the middle&apos;s distal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.mag[3]" valueReference="90" description="Inertial glove: magnetic field at the IMU on the middle&apos;s distal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.middle.distal.valid" valueReference="9" description="Inertial glove: whether the IMU on the middle&apos;s distal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.gyr[1]" valueReference="91" description="Inertial glove: angular rate of the IMU on the ring&apos;s proximal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.gyr[2]" valueReference="92" description="Inertial glove: angular rate of the IMU on the ring&apos;s proximal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.gyr[3]" valueReference="93" description="Inertial glove: angular rate of the IMU on the ring&apos;s proximal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.acc[1]" valueReference="94" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s proximal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.acc[2]" valueReference="95" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s proximal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.acc[3]" valueReference="96" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s proximal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.mag[1]" valueReference="97" description="Inertial glove: magnetic field at the IMU on the ring&apos;s proximal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.mag[2]" valueReference="98" description="Inertial glove: magnetic field at the IMU on the ring&apos;s proximal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.mag[3]" valueReference="99" description="Inertial glove: magnetic field at the IMU on the ring&apos;s proximal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.proximal.valid" valueReference="10" description="Inertial glove: whether the IMU on the ring&apos;s proximal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.gyr[1]" valueReference="100" description="Inertial glove: angular rate of the IMU on the ring&apos;s middle segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.gyr[2]" valueReference="101" description="Inertial glove: angular rate of the IMU on the ring&apos;s middle segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.gyr[3]" valueReference="102" description="Inertial glove: angular rate of the IMU on the ring&apos;s middle segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.acc[1]" valueReference="103" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s middle segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.acc[2]" valueReference="104" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s middle segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.acc[3]" valueReference="105" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s middle segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.mag[1]" valueReference="106" description="Inertial glove: magnetic field at the IMU on the ring&apos;s middle segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.mag[2]" valueReference="107" description="Inertial glove: magnetic field at the IMU on the ring&apos;s middle segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.mag[3]" valueReference="108" description="Inertial glove: magnetic field at the IMU on the ring&apos;s middle segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.middle.valid" valueReference="11" description="Inertial glove: whether the IMU on the ring&apos;s middle segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.gyr[1]" valueReference="109" description="Inertial glove: angular rate of the IMU on the ring&apos;s distal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.gyr[2]" valueReference="110" description="Inertial glove: angular rate of the IMU on the ring&apos;s distal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.gyr[3]" valueReference="111" description="Inertial glove: angular rate of the IMU on the ring&apos;s distal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.acc[1]" valueReference="112" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s distal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.acc[2]" valueReference="113" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s distal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.acc[3]" valueReference="114" description="Inertial glove: specific force (gravity and motion) of the IMU on the ring&apos;s distal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.mag[1]" valueReference="115" description="Inertial glove: magnetic field at the IMU on the ring&apos;s distal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.mag[2]" valueReference="116" description="Inertial glove: magnetic field at the IMU on the ring&apos;s distal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.mag[3]" valueReference="117" description="Inertial glove: magnetic field at the IMU on the ring&apos;s distal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.ring.distal.valid" valueReference="12" description="Inertial glove: whether the IMU on the ring&apos;s distal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.gyr[1]" valueReference="118" description="Inertial glove: angular rate of the IMU on the little&apos;s proximal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.gyr[2]" valueReference="119" description="Inertial glove: angular rate of the IMU on the little&apos;s proximal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.gyr[3]" valueReference="120" description="Inertial glove: angular rate of the IMU on the little&apos;s proximal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.acc[1]" valueReference="121" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s proximal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.acc[2]" valueReference="122" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s proximal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.acc[3]" valueReference="123" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s proximal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.mag[1]" valueReference="124" description="Inertial glove: magnetic field at the IMU on the little&apos;s proximal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.mag[2]" valueReference="125" description="Inertial glove: magnetic field at the IMU on the little&apos;s proximal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.mag[3]" valueReference="126" description="Inertial glove: magnetic field at the IMU on the little&apos;s proximal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.proximal.valid" valueReference="13" description="Inertial glove: whether the IMU on the little&apos;s proximal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.gyr[1]" valueReference="127" description="Inertial glove: angular rate of the IMU on the little&apos;s middle segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.gyr[2]" valueReference="128" description="Inertial glove: angular rate of the IMU on the little&apos;s middle segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.gyr[3]" valueReference="129" description="Inertial glove: angular rate of the IMU on the little&apos;s middle segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.acc[1]" valueReference="130" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s middle segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.acc[2]" valueReference="131" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s middle segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.acc[3]" valueReference="132" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s middle segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.mag[1]" valueReference="133" description="Inertial glove: magnetic field at the IMU on the little&apos;s middle segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.mag[2]" valueReference="134" description="Inertial glove: magnetic field at the IMU on the little&apos;s middle segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.mag[3]" valueReference="135" description="Inertial glove: magnetic field at the IMU on the little&apos;s middle segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.middle.valid" valueReference="14" description="Inertial glove: whether the IMU on the little&apos;s middle segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.gyr[1]" valueReference="136" description="Inertial glove: angular rate of the IMU on the little&apos;s distal segment about its x axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.gyr[2]" valueReference="137" description="Inertial glove: angular rate of the IMU on the little&apos;s distal segment about its y axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.gyr[3]" valueReference="138" description="Inertial glove: angular rate of the IMU on the little&apos;s distal segment about its z axis, rad/s." causality="input" variability="continuous">
      <Real declaredType="AngularVelocity" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.acc[1]" valueReference="139" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s distal segment along its x axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.acc[2]" valueReference="140" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s distal segment along its y axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.acc[3]" valueReference="141" description="Inertial glove: specific force (gravity and motion) of the IMU on the little&apos;s distal segment along its z axis, m/s2." causality="input" variability="continuous">
      <Real declaredType="Acceleration" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.mag[1]" valueReference="142" description="Inertial glove: magnetic field at the IMU on the little&apos;s distal segment along its x axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.mag[2]" valueReference="143" description="Inertial glove: magnetic field at the IMU on the little&apos;s distal segment along its y axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.mag[3]" valueReference="144" description="Inertial glove: magnetic field at the IMU on the little&apos;s distal segment along its z axis, uT." causality="input" variability="continuous">
      <Real declaredType="MagneticField" start="-40"/>
    </ScalarVariable>
    <ScalarVariable name="glove.imu.little.distal.valid" valueReference="15" description="Inertial glove: whether the IMU on the little&apos;s distal segment delivered this sample (false marks a dropout)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="glove.bend.thumb" valueReference="0" description="Bend glove: the thumb&apos;s flex-sensor reading, 10-bit ADC counts 0..1023 (0 = straight)." causality="input" variability="discrete">
      <Integer declaredType="AdcReading" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.bend.index" valueReference="1" description="Bend glove: the index&apos;s flex-sensor reading, 10-bit ADC counts 0..1023 (0 = straight)." causality="input" variability="discrete">
      <Integer declaredType="AdcReading" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.bend.middle" valueReference="2" description="Bend glove: the middle&apos;s flex-sensor reading, 10-bit ADC counts 0..1023 (0 = straight)." causality="input" variability="discrete">
      <Integer declaredType="AdcReading" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.bend.ring" valueReference="3" description="Bend glove: the ring&apos;s flex-sensor reading, 10-bit ADC counts 0..1023 (0 = straight)." causality="input" variability="discrete">
      <Integer declaredType="AdcReading" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.bend.little" valueReference="4" description="Bend glove: the little&apos;s flex-sensor reading, 10-bit ADC counts 0..1023 (0 = straight)." causality="input" variability="discrete">
      <Integer declaredType="AdcReading" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.thumb[1]" valueReference="145" description="Fingertip glove: the thumb&apos;s fingertip x coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.045683379957671244"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.thumb[2]" valueReference="146" description="Fingertip glove: the thumb&apos;s fingertip y coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.0628905827603914"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.thumb[3]" valueReference="147" description="Fingertip glove: the thumb&apos;s fingertip z coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.07611911422524463"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.index[1]" valueReference="148" description="Fingertip glove: the index&apos;s fingertip x coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.index[2]" valueReference="149" description="Fingertip glove: the index&apos;s fingertip y coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.133"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.index[3]" valueReference="150" description="Fingertip glove: the index&apos;s fingertip z coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.019000000000000003"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.middle[1]" valueReference="151" description="Fingertip glove: the middle&apos;s fingertip x coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.middle[2]" valueReference="152" description="Fingertip glove: the middle&apos;s fingertip y coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.14668"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.middle[3]" valueReference="153" description="Fingertip glove: the middle&apos;s fingertip z coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.ring[1]" valueReference="154" description="Fingertip glove: the ring&apos;s fingertip x coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.ring[2]" valueReference="155" description="Fingertip glove: the ring&apos;s fingertip y coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.13889"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.ring[3]" valueReference="156" description="Fingertip glove: the ring&apos;s fingertip z coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="-0.01805"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.little[1]" valueReference="157" description="Fingertip glove: the little&apos;s fingertip x coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.little[2]" valueReference="158" description="Fingertip glove: the little&apos;s fingertip y coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.11381000000000001"/>
    </ScalarVariable>
    <ScalarVariable name="glove.tip.little[3]" valueReference="159" description="Fingertip glove: the little&apos;s fingertip z coordinate in the hand frame, m." causality="input" variability="continuous">
      <Real declaredType="Length" start="-0.0342"/>
    </ScalarVariable>
    <ScalarVariable name="tracker.position[1]" valueReference="160" description="VR tracker: hand centre x coordinate in the operator frame (x forward, y left, z up), m." causality="input" variability="continuous">
      <Real declaredType="Length" start="0.35"/>
    </ScalarVariable>
    <ScalarVariable name="tracker.position[2]" valueReference="161" description="VR tracker: hand centre y coordinate in the operator frame (x forward, y left, z up), m." causality="input" variability="continuous">
      <Real declaredType="Length" start="-0.15"/>
    </ScalarVariable>
    <ScalarVariable name="tracker.position[3]" valueReference="162" description="VR tracker: hand centre z coordinate in the operator frame (x forward, y left, z up), m." causality="input" variability="continuous">
      <Real declaredType="Length" start="-0.3"/>
    </ScalarVariable>
    <ScalarVariable name="tracker.orientation[1]" valueReference="163" description="VR tracker: hand orientation in the operator frame, unit quaternion component w (w, x, y, z)." causality="input" variability="continuous">
      <Real declaredType="QuaternionComponent" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="tracker.orientation[2]" valueReference="164" description="VR tracker: hand orientation in the operator frame, unit quaternion component x (w, x, y, z)." causality="input" variability="continuous">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tracker.orientation[3]" valueReference="165" description="VR tracker: hand orientation in the operator frame, unit quaternion component y (w, x, y, z)." causality="input" variability="continuous">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tracker.orientation[4]" valueReference="166" description="VR tracker: hand orientation in the operator frame, unit quaternion component z (w, x, y, z)." causality="input" variability="continuous">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="robot" valueReference="0" description="Robot: a preset name (paper, iiwa14, panda) or a robot file *.toml (a relative path is in the FMU&apos;s resources, e.g. robots/paper.toml)." causality="parameter" variability="fixed" initial="exact">
      <String start="paper"/>
    </ScalarVariable>
    <ScalarVariable name="glove.kind" valueReference="1" description="Which glove inputs are used: inertial (glove.imu.*), bend (glove.bend.*) or fingertips (glove.tip.*)." causality="parameter" variability="fixed" initial="exact">
      <String start="inertial"/>
    </ScalarVariable>
    <ScalarVariable name="hand.operator.length" valueReference="167" description="Operator&apos;s hand length (wrist crease to middle fingertip), m; scales the default human hand model." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="HandLength" start="0.19"/>
    </ScalarVariable>
    <ScalarVariable name="hand.operator.file" valueReference="2" description="Operator hand model: empty for the human model scaled by hand.operator.length, or the name of a file resources/hands/&lt;name&gt;.toml." causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="hand.robot.file" valueReference="3" description="Robot hand model: empty for the robot file&apos;s own hand, or the name of a file resources/hands/&lt;name&gt;.toml." causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="calibration.mode" valueReference="4" description="Operator-to-robot calibration: fit (the default, as teleglove plan does: the operator holds still for calibration.fit_duration at the start, the arm holds its home pose meanwhile, and the mean tracker pose of that time then maps onto the tool of the calibration&apos;s reference configuration, near home with margin to the limits, which the arm moves to smoothly), nominal (the same for an outstretched arm, palm down; no wait), explicit (calibration.eyes_rotation, robot_shoulder, scale and hand_to_tool as given) or body (an arm of a two-arm body, robot = ar601/left or ar601/right: fitted as fit, but both hands in one shared body frame, as the bridge&apos;s shared world maps them: one map from the operator&apos;s body centre, midway between calibration.operator_shoulder and its mirror image, onto the body&apos;s origin, with one scale for both arms, so two instances, one per arm, keep the vector between the hands, scaled)." causality="parameter" variability="fixed" initial="exact">
      <String start="fit"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.file" valueReference="5" description="A saved operator calibration, as teleglove calibrate writes it (and bridge --calibration reads it): a file path (relative: in the FMU&apos;s resources), a file: URI, or the file&apos;s JSON text itself (starting with {). It gives the workspace mapping, the reference configuration the arm starts at, the hand length (unless hand.operator.file is set) and, for a bend glove, the polynomials (unless bend.calibrated is set), and calibration.mode is then not used. A file of another format version or for another robot is an error at fmi2ExitInitializationMode. Empty (the default): calibration.mode decides (fit: the online fit)." causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="calibration.fit_duration" valueReference="168" description="Calibration (mode fit): the tracker poses of this long after the first one are the reference pose; the hand may move at most 5 cm meanwhile (otherwise a warning, and the nominal calibration), s." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="CalibrationDuration" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.eyes_rotation[1]" valueReference="169" description="Calibration: (mode explicit) rotation from the operator frame to the robot base, unit quaternion component w (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.eyes_rotation[2]" valueReference="170" description="Calibration: (mode explicit) rotation from the operator frame to the robot base, unit quaternion component x (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.eyes_rotation[3]" valueReference="171" description="Calibration: (mode explicit) rotation from the operator frame to the robot base, unit quaternion component y (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.eyes_rotation[4]" valueReference="172" description="Calibration: (mode explicit) rotation from the operator frame to the robot base, unit quaternion component z (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.operator_shoulder[1]" valueReference="173" description="Calibration: the operator&apos;s shoulder (of the gloved arm) in the operator frame, in every mode, x coordinate, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.operator_shoulder[2]" valueReference="174" description="Calibration: the operator&apos;s shoulder (of the gloved arm) in the operator frame, in every mode, y coordinate, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Length" start="0.18"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.operator_shoulder[3]" valueReference="175" description="Calibration: the operator&apos;s shoulder (of the gloved arm) in the operator frame, in every mode, z coordinate, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Length" start="-0.2"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.operator_arm_length" valueReference="176" description="Calibration (modes fit and nominal): the operator&apos;s arm length, shoulder to palm centre outstretched; the workspace scale is the robot&apos;s arm length over it, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="ArmLength" start="0.6"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.robot_shoulder[1]" valueReference="177" description="Calibration: (mode explicit) the robot&apos;s shoulder in the robot base frame, x coordinate, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.robot_shoulder[2]" valueReference="178" description="Calibration: (mode explicit) the robot&apos;s shoulder in the robot base frame, y coordinate, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Length" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.robot_shoulder[3]" valueReference="179" description="Calibration: (mode explicit) the robot&apos;s shoulder in the robot base frame, z coordinate, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Length" start="0.36"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.scale" valueReference="180" description="Calibration (mode explicit): workspace scale, robot arm length over operator arm length." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Scale" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.hand_to_tool[1]" valueReference="181" description="Calibration: (mode explicit) rotation from the operator&apos;s hand frame to the robot&apos;s tool frame, unit quaternion component w (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.hand_to_tool[2]" valueReference="182" description="Calibration: (mode explicit) rotation from the operator&apos;s hand frame to the robot&apos;s tool frame, unit quaternion component x (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.hand_to_tool[3]" valueReference="183" description="Calibration: (mode explicit) rotation from the operator&apos;s hand frame to the robot&apos;s tool frame, unit quaternion component y (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="calibration.hand_to_tool[4]" valueReference="184" description="Calibration: (mode explicit) rotation from the operator&apos;s hand frame to the robot&apos;s tool frame, unit quaternion component z (w, x, y, z)." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="QuaternionComponent" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="limits.velocity_scale" valueReference="185" description="Limits: fraction of the robot&apos;s joint velocity limits the trajectory may use." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="LimitFraction" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="limits.acceleration_scale" valueReference="186" description="Limits: fraction of the robot&apos;s joint acceleration and jerk limits the trajectory may use." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="LimitFraction" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="control_period" valueReference="187" description="Control period of the pipeline, s: fmi2DoStep runs one pipeline step at every multiple of it." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="ControlPeriod" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="input_period" valueReference="188" description="Expected period of the tracker poses, s: the arm&apos;s tracking horizon and how long it coasts between poses." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="InputPeriod" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="stale_timeout" valueReference="189" description="An input stream that sends nothing good for this long brings the robot to a smooth stop, s." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="InputPeriod" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="bend.calibrated" valueReference="16" description="Bend glove: true when the bend.&lt;finger&gt;.* polynomials are given (needed for glove.kind = bend, whose frames are otherwise rejected: fmi2ExitInitializationMode then fails)." causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.centre" valueReference="190" description="Bend glove: the thumb&apos;s polynomial phi(u) takes u = (reading - centre) / half_span; the reading mapped to u = 0, ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.half_span" valueReference="191" description="Bend glove: the thumb&apos;s reading distance mapped to u = 1 (positive), ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.phi[1]" valueReference="192" description="Bend glove: coefficient c_0 of the thumb&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.phi[2]" valueReference="193" description="Bend glove: coefficient c_1 of the thumb&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.phi[3]" valueReference="194" description="Bend glove: coefficient c_2 of the thumb&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.phi[4]" valueReference="195" description="Bend glove: coefficient c_3 of the thumb&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.phi[5]" valueReference="196" description="Bend glove: coefficient c_4 of the thumb&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.thumb.phi[6]" valueReference="197" description="Bend glove: coefficient c_5 of the thumb&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.centre" valueReference="198" description="Bend glove: the index&apos;s polynomial phi(u) takes u = (reading - centre) / half_span; the reading mapped to u = 0, ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.half_span" valueReference="199" description="Bend glove: the index&apos;s reading distance mapped to u = 1 (positive), ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.phi[1]" valueReference="200" description="Bend glove: coefficient c_0 of the index&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.phi[2]" valueReference="201" description="Bend glove: coefficient c_1 of the index&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.phi[3]" valueReference="202" description="Bend glove: coefficient c_2 of the index&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.phi[4]" valueReference="203" description="Bend glove: coefficient c_3 of the index&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.phi[5]" valueReference="204" description="Bend glove: coefficient c_4 of the index&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.index.phi[6]" valueReference="205" description="Bend glove: coefficient c_5 of the index&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.centre" valueReference="206" description="Bend glove: the middle&apos;s polynomial phi(u) takes u = (reading - centre) / half_span; the reading mapped to u = 0, ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.half_span" valueReference="207" description="Bend glove: the middle&apos;s reading distance mapped to u = 1 (positive), ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.phi[1]" valueReference="208" description="Bend glove: coefficient c_0 of the middle&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.phi[2]" valueReference="209" description="Bend glove: coefficient c_1 of the middle&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.phi[3]" valueReference="210" description="Bend glove: coefficient c_2 of the middle&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.phi[4]" valueReference="211" description="Bend glove: coefficient c_3 of the middle&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.phi[5]" valueReference="212" description="Bend glove: coefficient c_4 of the middle&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.middle.phi[6]" valueReference="213" description="Bend glove: coefficient c_5 of the middle&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.centre" valueReference="214" description="Bend glove: the ring&apos;s polynomial phi(u) takes u = (reading - centre) / half_span; the reading mapped to u = 0, ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.half_span" valueReference="215" description="Bend glove: the ring&apos;s reading distance mapped to u = 1 (positive), ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.phi[1]" valueReference="216" description="Bend glove: coefficient c_0 of the ring&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.phi[2]" valueReference="217" description="Bend glove: coefficient c_1 of the ring&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.phi[3]" valueReference="218" description="Bend glove: coefficient c_2 of the ring&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.phi[4]" valueReference="219" description="Bend glove: coefficient c_3 of the ring&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.phi[5]" valueReference="220" description="Bend glove: coefficient c_4 of the ring&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.ring.phi[6]" valueReference="221" description="Bend glove: coefficient c_5 of the ring&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.centre" valueReference="222" description="Bend glove: the little&apos;s polynomial phi(u) takes u = (reading - centre) / half_span; the reading mapped to u = 0, ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.half_span" valueReference="223" description="Bend glove: the little&apos;s reading distance mapped to u = 1 (positive), ADC counts." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="AdcCounts" start="511.5"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.phi[1]" valueReference="224" description="Bend glove: coefficient c_0 of the little&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.phi[2]" valueReference="225" description="Bend glove: coefficient c_1 of the little&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.phi[3]" valueReference="226" description="Bend glove: coefficient c_2 of the little&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.phi[4]" valueReference="227" description="Bend glove: coefficient c_3 of the little&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.phi[5]" valueReference="228" description="Bend glove: coefficient c_4 of the little&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bend.little.phi[6]" valueReference="229" description="Bend glove: coefficient c_5 of the little&apos;s calibrated polynomial phi = c_0 + c_1 u + ... + c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="safety.scene" valueReference="6" description="Collision guard (on by default): default (the robot preset&apos;s scene, robots/&lt;name&gt;.scene.toml, with the robot&apos;s own body; no guard for a robot without a collision model), none (no guard), or a scene file *.toml (a relative path is in the FMU&apos;s resources). With a guard no commanded row brings two checked bodies closer than safety.margin." causality="parameter" variability="fixed" initial="exact">
      <String start="default"/>
    </ScalarVariable>
    <ScalarVariable name="safety.margin" valueReference="230" description="Collision guard: the smallest distance allowed between two checked bodies, m." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Length" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="arm.q[1]" valueReference="231" description="Commanded position of arm joint 1 (shoulder 1-3, elbow 4, wrist 5-7), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.q[2]" valueReference="232" description="Commanded position of arm joint 2 (shoulder 1-3, elbow 4, wrist 5-7), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.q[3]" valueReference="233" description="Commanded position of arm joint 3 (shoulder 1-3, elbow 4, wrist 5-7), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.q[4]" valueReference="234" description="Commanded position of arm joint 4 (shoulder 1-3, elbow 4, wrist 5-7), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.q[5]" valueReference="235" description="Commanded position of arm joint 5 (shoulder 1-3, elbow 4, wrist 5-7), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.q[6]" valueReference="236" description="Commanded position of arm joint 6 (shoulder 1-3, elbow 4, wrist 5-7), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.q[7]" valueReference="237" description="Commanded position of arm joint 7 (shoulder 1-3, elbow 4, wrist 5-7), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.qd[1]" valueReference="238" description="Commanded velocity of arm joint 1, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="arm.qd[2]" valueReference="239" description="Commanded velocity of arm joint 2, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="arm.qd[3]" valueReference="240" description="Commanded velocity of arm joint 3, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="arm.qd[4]" valueReference="241" description="Commanded velocity of arm joint 4, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="arm.qd[5]" valueReference="242" description="Commanded velocity of arm joint 5, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="arm.qd[6]" valueReference="243" description="Commanded velocity of arm joint 6, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="arm.qd[7]" valueReference="244" description="Commanded velocity of arm joint 7, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.thumb.q[1]" valueReference="245" description="Commanded flexion of the robot thumb&apos;s CMC joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.thumb.q[2]" valueReference="246" description="Commanded flexion of the robot thumb&apos;s MCP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.thumb.q[3]" valueReference="247" description="Commanded flexion of the robot thumb&apos;s IP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.thumb.qd[1]" valueReference="248" description="Commanded flexion velocity of the robot thumb&apos;s CMC joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.thumb.qd[2]" valueReference="249" description="Commanded flexion velocity of the robot thumb&apos;s MCP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.thumb.qd[3]" valueReference="250" description="Commanded flexion velocity of the robot thumb&apos;s IP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.index.q[1]" valueReference="251" description="Commanded flexion of the robot index&apos;s MCP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.index.q[2]" valueReference="252" description="Commanded flexion of the robot index&apos;s PIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.index.q[3]" valueReference="253" description="Commanded flexion of the robot index&apos;s DIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.index.qd[1]" valueReference="254" description="Commanded flexion velocity of the robot index&apos;s MCP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.index.qd[2]" valueReference="255" description="Commanded flexion velocity of the robot index&apos;s PIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.index.qd[3]" valueReference="256" description="Commanded flexion velocity of the robot index&apos;s DIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.middle.q[1]" valueReference="257" description="Commanded flexion of the robot middle&apos;s MCP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.middle.q[2]" valueReference="258" description="Commanded flexion of the robot middle&apos;s PIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.middle.q[3]" valueReference="259" description="Commanded flexion of the robot middle&apos;s DIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.middle.qd[1]" valueReference="260" description="Commanded flexion velocity of the robot middle&apos;s MCP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.middle.qd[2]" valueReference="261" description="Commanded flexion velocity of the robot middle&apos;s PIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.middle.qd[3]" valueReference="262" description="Commanded flexion velocity of the robot middle&apos;s DIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.ring.q[1]" valueReference="263" description="Commanded flexion of the robot ring&apos;s MCP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.ring.q[2]" valueReference="264" description="Commanded flexion of the robot ring&apos;s PIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.ring.q[3]" valueReference="265" description="Commanded flexion of the robot ring&apos;s DIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.ring.qd[1]" valueReference="266" description="Commanded flexion velocity of the robot ring&apos;s MCP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.ring.qd[2]" valueReference="267" description="Commanded flexion velocity of the robot ring&apos;s PIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.ring.qd[3]" valueReference="268" description="Commanded flexion velocity of the robot ring&apos;s DIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.little.q[1]" valueReference="269" description="Commanded flexion of the robot little&apos;s MCP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.little.q[2]" valueReference="270" description="Commanded flexion of the robot little&apos;s PIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.little.q[3]" valueReference="271" description="Commanded flexion of the robot little&apos;s DIP joint, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.little.qd[1]" valueReference="272" description="Commanded flexion velocity of the robot little&apos;s MCP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.little.qd[2]" valueReference="273" description="Commanded flexion velocity of the robot little&apos;s PIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.little.qd[3]" valueReference="274" description="Commanded flexion velocity of the robot little&apos;s DIP joint, rad/s." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity"/>
    </ScalarVariable>
    <ScalarVariable name="hand.thumb.phi" valueReference="275" description="Polar angle phi = atan2(D_x, D_y) of the robot thumb&apos;s tip at its commanded joints (formula 1), which follows the operator&apos;s, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.index.phi" valueReference="276" description="Polar angle phi = atan2(D_x, D_y) of the robot index&apos;s tip at its commanded joints (formula 1), which follows the operator&apos;s, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.middle.phi" valueReference="277" description="Polar angle phi = atan2(D_x, D_y) of the robot middle&apos;s tip at its commanded joints (formula 1), which follows the operator&apos;s, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.ring.phi" valueReference="278" description="Polar angle phi = atan2(D_x, D_y) of the robot ring&apos;s tip at its commanded joints (formula 1), which follows the operator&apos;s, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="hand.little.phi" valueReference="279" description="Polar angle phi = atan2(D_x, D_y) of the robot little&apos;s tip at its commanded joints (formula 1), which follows the operator&apos;s, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="status" valueReference="5" description="Pipeline status of the last step: 0 = waiting (no input yet, holding the home pose), 1 = tracking, 2 = limited (a target was clamped into the joint limits), 3 = rejected (an input was rejected; going on to the last good target), 4 = unreachable (following the closest reachable pose), 5 = stale (an input stream stopped; stopping smoothly), 6 = collision_guard (the collision guard holds the arm at the margin&apos;s boundary), 7 = workspace_limited (the hand target was clamped into the guard&apos;s workspace)." causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="reachable" valueReference="17" description="Whether the arm&apos;s joint target reaches the hand target: position residual &lt;= 1 mm and rotation residual &lt;= 0.01 rad." causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="ik.position_residual" valueReference="280" description="Distance between the tool position at the arm&apos;s joint target and the hand target, m." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length"/>
    </ScalarVariable>
    <ScalarVariable name="ik.rotation_residual" valueReference="281" description="Angle between the tool orientation at the arm&apos;s joint target and the hand target, rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="rejected" valueReference="6" description="Number of glove frames and tracker poses the pipeline rejected so far (non-finite or out of range)." causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="safety.min_distance" valueReference="282" description="Collision guard: the smallest distance between two checked bodies (links, hand, body, scene; for an arm of a two-arm body also the other arm at other_arm.q, exactly) at the commanded row, m; -1 without a guard (safety.scene = none)." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length"/>
    </ScalarVariable>
    <ScalarVariable name="clutch.engaged" valueReference="18" description="The operator&apos;s clutch: true copies the operator; false disengages (the arm comes to a smooth stop and holds, the hand moves freely). The next true re-anchors the mapping: the robot continues from where it stands (clutch.anchor)." causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="stop" valueReference="19" description="The latched stop: true stops the arm and the fingers as fast as their acceleration and jerk limits allow and keeps them stopped, refusing every input, until stop_reset (setting stop back to false does not release it)." causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="stop_reset" valueReference="20" description="true (with stop false) releases a latched stop: the clutch is then disengaged until clutch.engaged engages it (set it false and true again, or it engages at the next step when already true)." causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="clutch.anchor" valueReference="7" description="What a re-engage re-anchors: position (the offset between the mapped hand and the tool position) or pose (the orientation too)." causality="parameter" variability="fixed" initial="exact">
      <String start="position"/>
    </ScalarVariable>
    <ScalarVariable name="clutch.fist_hold" valueReference="283" description="The glove gesture that toggles the clutch (for gloves without a button): a fist (mean finger flexion &gt;= 1 rad) held this long, s; 0 turns the gesture off." causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="CalibrationDuration" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="clutch.state" valueReference="7" description="The clutch: 0 = engaged (copying the operator), 1 = disengaged (the arm holds), 2 = stopped (the latched stop: every input refused until stop_reset)." causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.connected" valueReference="21" description="For an arm of a two-arm body (robot = ar601/left or ar601/right): true takes the other arm from other_arm.q, other_arm.q_min and other_arm.q_max (wire them from the other arm&apos;s instance&apos;s arm.q, arm.box_min and arm.box_max), and the guard keeps the margin from it wherever it is in the joint box spanned by q_min, q_max and q; false: the other arm stands at its rest configuration (the body file&apos;s). Ignored for a single-arm robot." causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q[1]" valueReference="284" description="With other_arm.connected: the other arm&apos;s commanded position of joint 1 (its arm.q[1]), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q[2]" valueReference="285" description="With other_arm.connected: the other arm&apos;s commanded position of joint 2 (its arm.q[2]), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q[3]" valueReference="286" description="With other_arm.connected: the other arm&apos;s commanded position of joint 3 (its arm.q[3]), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q[4]" valueReference="287" description="With other_arm.connected: the other arm&apos;s commanded position of joint 4 (its arm.q[4]), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q[5]" valueReference="288" description="With other_arm.connected: the other arm&apos;s commanded position of joint 5 (its arm.q[5]), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q[6]" valueReference="289" description="With other_arm.connected: the other arm&apos;s commanded position of joint 6 (its arm.q[6]), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q[7]" valueReference="290" description="With other_arm.connected: the other arm&apos;s commanded position of joint 7 (its arm.q[7]), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_min[1]" valueReference="291" description="With other_arm.connected: the lowest position of the other arm&apos;s joint 1 until the next communication point (its arm.box_min[1]; its arm.q[1] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_min[2]" valueReference="292" description="With other_arm.connected: the lowest position of the other arm&apos;s joint 2 until the next communication point (its arm.box_min[2]; its arm.q[2] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_min[3]" valueReference="293" description="With other_arm.connected: the lowest position of the other arm&apos;s joint 3 until the next communication point (its arm.box_min[3]; its arm.q[3] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_min[4]" valueReference="294" description="With other_arm.connected: the lowest position of the other arm&apos;s joint 4 until the next communication point (its arm.box_min[4]; its arm.q[4] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_min[5]" valueReference="295" description="With other_arm.connected: the lowest position of the other arm&apos;s joint 5 until the next communication point (its arm.box_min[5]; its arm.q[5] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_min[6]" valueReference="296" description="With other_arm.connected: the lowest position of the other arm&apos;s joint 6 until the next communication point (its arm.box_min[6]; its arm.q[6] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_min[7]" valueReference="297" description="With other_arm.connected: the lowest position of the other arm&apos;s joint 7 until the next communication point (its arm.box_min[7]; its arm.q[7] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_max[1]" valueReference="298" description="With other_arm.connected: the highest position of the other arm&apos;s joint 1 until the next communication point (its arm.box_max[1]; its arm.q[1] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_max[2]" valueReference="299" description="With other_arm.connected: the highest position of the other arm&apos;s joint 2 until the next communication point (its arm.box_max[2]; its arm.q[2] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_max[3]" valueReference="300" description="With other_arm.connected: the highest position of the other arm&apos;s joint 3 until the next communication point (its arm.box_max[3]; its arm.q[3] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_max[4]" valueReference="301" description="With other_arm.connected: the highest position of the other arm&apos;s joint 4 until the next communication point (its arm.box_max[4]; its arm.q[4] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_max[5]" valueReference="302" description="With other_arm.connected: the highest position of the other arm&apos;s joint 5 until the next communication point (its arm.box_max[5]; its arm.q[5] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_max[6]" valueReference="303" description="With other_arm.connected: the highest position of the other arm&apos;s joint 6 until the next communication point (its arm.box_max[6]; its arm.q[6] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="other_arm.q_max[7]" valueReference="304" description="With other_arm.connected: the highest position of the other arm&apos;s joint 7 until the next communication point (its arm.box_max[7]; its arm.q[7] for a plain position), rad." causality="input" variability="continuous">
      <Real declaredType="Angle" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_min[1]" valueReference="305" description="This arm&apos;s motion box: the lowest position arm joint 1 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_min[1]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_min[2]" valueReference="306" description="This arm&apos;s motion box: the lowest position arm joint 2 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_min[2]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_min[3]" valueReference="307" description="This arm&apos;s motion box: the lowest position arm joint 3 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_min[3]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_min[4]" valueReference="308" description="This arm&apos;s motion box: the lowest position arm joint 4 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_min[4]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_min[5]" valueReference="309" description="This arm&apos;s motion box: the lowest position arm joint 5 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_min[5]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_min[6]" valueReference="310" description="This arm&apos;s motion box: the lowest position arm joint 6 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_min[6]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_min[7]" valueReference="311" description="This arm&apos;s motion box: the lowest position arm joint 7 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_min[7]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_max[1]" valueReference="312" description="This arm&apos;s motion box: the highest position arm joint 1 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_max[1]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_max[2]" valueReference="313" description="This arm&apos;s motion box: the highest position arm joint 2 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_max[2]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_max[3]" valueReference="314" description="This arm&apos;s motion box: the highest position arm joint 3 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_max[3]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_max[4]" valueReference="315" description="This arm&apos;s motion box: the highest position arm joint 4 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_max[4]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_max[5]" valueReference="316" description="This arm&apos;s motion box: the highest position arm joint 5 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_max[5]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_max[6]" valueReference="317" description="This arm&apos;s motion box: the highest position arm joint 6 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_max[6]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="arm.box_max[7]" valueReference="318" description="This arm&apos;s motion box: the highest position arm joint 7 takes while the current plan stands, its stop included (wire to the other arm&apos;s other_arm.q_max[7]), rad." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="safety.other_arm_distance" valueReference="319" description="For an arm of a two-arm body: the smallest distance between this arm&apos;s links and hand at the commanded row and the other arm&apos;s at other_arm.q (at rest while not connected), m; -1 for a single-arm robot or without a guard." causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="261"/>
      <Unknown index="262"/>
      <Unknown index="263"/>
      <Unknown index="264"/>
      <Unknown index="265"/>
      <Unknown index="266"/>
      <Unknown index="267"/>
      <Unknown index="268"/>
      <Unknown index="269"/>
      <Unknown index="270"/>
      <Unknown index="271"/>
      <Unknown index="272"/>
      <Unknown index="273"/>
      <Unknown index="274"/>
      <Unknown index="275"/>
      <Unknown index="276"/>
      <Unknown index="277"/>
      <Unknown index="278"/>
      <Unknown index="279"/>
      <Unknown index="280"/>
      <Unknown index="281"/>
      <Unknown index="282"/>
      <Unknown index="283"/>
      <Unknown index="284"/>
      <Unknown index="285"/>
      <Unknown index="286"/>
      <Unknown index="287"/>
      <Unknown index="288"/>
      <Unknown index="289"/>
      <Unknown index="290"/>
      <Unknown index="291"/>
      <Unknown index="292"/>
      <Unknown index="293"/>
      <Unknown index="294"/>
      <Unknown index="295"/>
      <Unknown index="296"/>
      <Unknown index="297"/>
      <Unknown index="298"/>
      <Unknown index="299"/>
      <Unknown index="300"/>
      <Unknown index="301"/>
      <Unknown index="302"/>
      <Unknown index="303"/>
      <Unknown index="304"/>
      <Unknown index="305"/>
      <Unknown index="306"/>
      <Unknown index="307"/>
      <Unknown index="308"/>
      <Unknown index="309"/>
      <Unknown index="310"/>
      <Unknown index="311"/>
      <Unknown index="312"/>
      <Unknown index="313"/>
      <Unknown index="314"/>
      <Unknown index="315"/>
      <Unknown index="321"/>
      <Unknown index="344"/>
      <Unknown index="345"/>
      <Unknown index="346"/>
      <Unknown index="347"/>
      <Unknown index="348"/>
      <Unknown index="349"/>
      <Unknown index="350"/>
      <Unknown index="351"/>
      <Unknown index="352"/>
      <Unknown index="353"/>
      <Unknown index="354"/>
      <Unknown index="355"/>
      <Unknown index="356"/>
      <Unknown index="357"/>
      <Unknown index="358"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="261"/>
      <Unknown index="262"/>
      <Unknown index="263"/>
      <Unknown index="264"/>
      <Unknown index="265"/>
      <Unknown index="266"/>
      <Unknown index="267"/>
      <Unknown index="268"/>
      <Unknown index="269"/>
      <Unknown index="270"/>
      <Unknown index="271"/>
      <Unknown index="272"/>
      <Unknown index="273"/>
      <Unknown index="274"/>
      <Unknown index="275"/>
      <Unknown index="276"/>
      <Unknown index="277"/>
      <Unknown index="278"/>
      <Unknown index="279"/>
      <Unknown index="280"/>
      <Unknown index="281"/>
      <Unknown index="282"/>
      <Unknown index="283"/>
      <Unknown index="284"/>
      <Unknown index="285"/>
      <Unknown index="286"/>
      <Unknown index="287"/>
      <Unknown index="288"/>
      <Unknown index="289"/>
      <Unknown index="290"/>
      <Unknown index="291"/>
      <Unknown index="292"/>
      <Unknown index="293"/>
      <Unknown index="294"/>
      <Unknown index="295"/>
      <Unknown index="296"/>
      <Unknown index="297"/>
      <Unknown index="298"/>
      <Unknown index="299"/>
      <Unknown index="300"/>
      <Unknown index="301"/>
      <Unknown index="302"/>
      <Unknown index="303"/>
      <Unknown index="304"/>
      <Unknown index="305"/>
      <Unknown index="306"/>
      <Unknown index="307"/>
      <Unknown index="308"/>
      <Unknown index="309"/>
      <Unknown index="310"/>
      <Unknown index="311"/>
      <Unknown index="312"/>
      <Unknown index="313"/>
      <Unknown index="314"/>
      <Unknown index="315"/>
      <Unknown index="321"/>
      <Unknown index="344"/>
      <Unknown index="345"/>
      <Unknown index="346"/>
      <Unknown index="347"/>
      <Unknown index="348"/>
      <Unknown index="349"/>
      <Unknown index="350"/>
      <Unknown index="351"/>
      <Unknown index="352"/>
      <Unknown index="353"/>
      <Unknown index="354"/>
      <Unknown index="355"/>
      <Unknown index="356"/>
      <Unknown index="357"/>
      <Unknown index="358"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
