<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-24T22:39:22.271509+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="two_way.nod.xml"/>
        <edge-files value="two_way.edg.xml"/>
    </input>

    <output>
        <output-file value="two_way.net.xml"/>
    </output>

    <processing>
        <opposites.guess value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,1500.00,0.00" origBoundary="0.00,0.00,1500.00,0.00" projParameter="!"/>

    <edge id="-road" from="east" to="west" priority="-1">
        <lane id="-road_0" index="0" speed="20.00" length="1500.00" width="3.20" shape="1500.00,1.60 0.00,1.60">
            <neigh lane="road_0"/>
        </lane>
    </edge>
    <edge id="road" from="west" to="east" priority="-1">
        <lane id="road_0" index="0" speed="20.00" length="1500.00" width="3.20" shape="0.00,-1.60 1500.00,-1.60">
            <neigh lane="-road_0"/>
        </lane>
    </edge>

    <junction id="east" type="dead_end" x="1500.00" y="0.00" incLanes="road_0" intLanes="" shape="1500.00,0.00 1500.00,-3.20 1500.00,0.00"/>
    <junction id="west" type="dead_end" x="0.00" y="0.00" incLanes="-road_0" intLanes="" shape="0.00,0.00 0.00,3.20 0.00,0.00"/>

</net>
