<?xml version="1.0" encoding="utf-8" ?>
<!-- OSP-IS variable groups of knuckle.fmu: the load on the base as forces and moments,
     positions as linear displacements, the joint angles as angular displacements. -->
<OspModelDescription xmlns="https://open-simulation-platform.com/OspModelDescription/1.0.0" version="1.0">
    <VariableGroups>
        <Force name="craneForce">
            <Variable ref="craneForce[1]"/>
            <Variable ref="craneForce[2]"/>
            <Variable ref="craneForce[3]"/>
        </Force>
        <Torque name="craneMoment">
            <Variable ref="craneMoment[1]"/>
            <Variable ref="craneMoment[2]"/>
            <Variable ref="craneMoment[3]"/>
        </Torque>
        <LinearDisplacement name="tipPosition">
            <Variable ref="tipPosition[1]"/>
            <Variable ref="tipPosition[2]"/>
            <Variable ref="tipPosition[3]"/>
        </LinearDisplacement>
        <LinearDisplacement name="loadPosition">
            <Variable ref="loadPosition[1]"/>
            <Variable ref="loadPosition[2]"/>
            <Variable ref="loadPosition[3]"/>
        </LinearDisplacement>
        <AngularDisplacement name="state">
            <Variable ref="state[1]"/>
            <Variable ref="state[2]"/>
            <Variable ref="state[3]"/>
        </AngularDisplacement>
    </VariableGroups>
</OspModelDescription>
