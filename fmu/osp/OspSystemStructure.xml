<?xml version="1.0" encoding="utf-8" ?>
<!-- An OSP case: knuckle's crane (knuckle.fmu, built with `knuckle fmu`) driven by a
     set-point source (SetPointSource.fmu, built with `pythonfmu build -f setpoint_source.py`).
     The source steps the lower actuator's set-point to 1 at t = 0.5 s; the case steps at
     1 ms (the crane's communication step), the source every 10 ms. Run it with libcosim
     (libcosimpy's CosimExecution.from_osp_config_file, or cosim run). -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
    <StartTime>0.0</StartTime>
    <BaseStepSize>0.001</BaseStepSize>
    <Algorithm>fixedStep</Algorithm>
    <Simulators>
        <Simulator name="crane" source="knuckle.fmu">
            <InitialValues>
                <!-- Lab test 1's pose: theta2 = 30.2 deg, theta3 = -90.5 deg (in rad). -->
                <InitialValue variable="input_theta1_init"><Real value="0.0"/></InitialValue>
                <InitialValue variable="input_theta2_init"><Real value="0.5270894341022875"/></InitialValue>
                <InitialValue variable="input_theta3_init"><Real value="-1.5795229730548683"/></InitialValue>
                <InitialValue variable="m0"><Real value="16.0"/></InitialValue>
            </InitialValues>
        </Simulator>
        <Simulator name="source" source="SetPointSource.fmu" stepSize="0.01">
            <InitialValues>
                <InitialValue variable="start"><Real value="0.5"/></InitialValue>
                <InitialValue variable="value"><Real value="1.0"/></InitialValue>
            </InitialValues>
        </Simulator>
    </Simulators>
    <Connections>
        <VariableConnection>
            <Variable simulator="source" name="setPoint"/>
            <Variable simulator="crane" name="craneSetPoint1[2]"/>
        </VariableConnection>
    </Connections>
</OspSystemStructure>
