<?xml version="1.0" encoding="utf-8"?>
<!--
  The GenICam description of gonio-sim's camera (docs/simulator.md, "Simulated camera"),
  served zipped through the U3V manifest as a real camera serves its own. Feature names and
  units follow the SFNC; the registers behind them are the simulated camera's
  (sim/src/camera_device.cc), little-endian, from 0x10000000 (sim::U3vDevice::kUserRegistersStart):

    0x00 SensorWidth      RO  u32        0x24 AcquisitionStart  WO  write 1
    0x04 SensorHeight     RO  u32        0x28 AcquisitionStop   WO  write 1
    0x08 Width            RW  u32        0x2C TriggerSoftware   WO  write 1
    0x0C Height           RW  u32        0x30 ExposureTimeRaw   RW  u32, 2 µs steps
    0x10 OffsetX          RW  u32        0x34 Gain              RW  float32, dB
    0x14 OffsetY          RW  u32        0x38 BlackLevelRaw     RW  u32, 1/4 DN steps
    0x18 PixelFormat      RW  u32 PFNC   0x3C DeviceTemperature RO  s32, 0.1 °C steps
    0x1C PayloadSize      RO  u32        0x40 AcquisitionStatus RO  bit 0: acquiring
    0x20 AcquisitionControl RW: bit 0 TriggerMode (1 = On), bits 4..7 TriggerSource
         (0 = Software), bits 8..9 AcquisitionMode (0 = Continuous, 1 = SingleFrame)
    0x44 Width's and Height's increment (also their minimum), 0x48 OffsetX's and OffsetY's
         increment: RO u32 each, low half x, high half y ([sim.camera.roi])
-->
<RegisterDescription
    ModelName="gonio-sim-camera" VendorName="gonio"
    ToolTip="The simulated camera of gonio-sim"
    StandardNameSpace="None"
    SchemaMajorVersion="1" SchemaMinorVersion="1" SchemaSubMinorVersion="0"
    MajorVersion="1" MinorVersion="0" SubMinorVersion="0"
    ProductGuid="6f1c3b1e-5a0d-4c39-9d0e-2d7c6a8e1a01"
    VersionGuid="0b7f6a2c-1e44-4b8e-a3f1-3c9d2e5f7a10"
    xmlns="http://www.genicam.org/GenApi/Version_1_1"
    xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:schemaLocation="http://www.genicam.org/GenApi/Version_1_1 http://www.genicam.org/GenApi/GenApiSchema_Version_1_1.xsd">

  <Category Name="Root" NameSpace="Standard">
    <pFeature>ImageFormatControl</pFeature>
    <pFeature>AcquisitionControl</pFeature>
    <pFeature>AnalogControl</pFeature>
    <pFeature>DeviceControl</pFeature>
  </Category>

  <Category Name="ImageFormatControl" NameSpace="Standard">
    <pFeature>SensorWidth</pFeature>
    <pFeature>SensorHeight</pFeature>
    <pFeature>Width</pFeature>
    <pFeature>Height</pFeature>
    <pFeature>OffsetX</pFeature>
    <pFeature>OffsetY</pFeature>
    <pFeature>PixelFormat</pFeature>
    <pFeature>PayloadSize</pFeature>
  </Category>

  <Category Name="AcquisitionControl" NameSpace="Standard">
    <pFeature>AcquisitionMode</pFeature>
    <pFeature>AcquisitionStart</pFeature>
    <pFeature>AcquisitionStop</pFeature>
    <pFeature>TriggerMode</pFeature>
    <pFeature>TriggerSource</pFeature>
    <pFeature>TriggerSoftware</pFeature>
    <pFeature>ExposureTime</pFeature>
  </Category>

  <Category Name="AnalogControl" NameSpace="Standard">
    <pFeature>Gain</pFeature>
    <pFeature>BlackLevel</pFeature>
  </Category>

  <Category Name="DeviceControl" NameSpace="Standard">
    <pFeature>DeviceTemperature</pFeature>
  </Category>

  <!-- Image format -->
  <Integer Name="SensorWidth" NameSpace="Standard">
    <ToolTip>Width of the sensor in pixels</ToolTip>
    <pValue>SensorWidthReg</pValue>
    <Unit>px</Unit>
  </Integer>
  <IntReg Name="SensorWidthReg">
    <Address>0x10000000</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <Integer Name="SensorHeight" NameSpace="Standard">
    <ToolTip>Height of the sensor in pixels</ToolTip>
    <pValue>SensorHeightReg</pValue>
    <Unit>px</Unit>
  </Integer>
  <IntReg Name="SensorHeightReg">
    <Address>0x10000004</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <Integer Name="Width" NameSpace="Standard">
    <ToolTip>Width of the image delivered, in pixels</ToolTip>
    <pIsLocked>AcquisitionActive</pIsLocked>
    <pValue>WidthReg</pValue>
    <pMin>WidthInc</pMin>
    <pMax>WidthMax</pMax>
    <pInc>WidthInc</pInc>
    <Unit>px</Unit>
  </Integer>
  <IntReg Name="WidthReg">
    <Address>0x10000008</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>
  <IntSwissKnife Name="WidthMax">
    <pVariable Name="SW">SensorWidth</pVariable>
    <pVariable Name="OX">OffsetX</pVariable>
    <Formula>SW - OX</Formula>
  </IntSwissKnife>

  <Integer Name="Height" NameSpace="Standard">
    <ToolTip>Height of the image delivered, in pixels</ToolTip>
    <pIsLocked>AcquisitionActive</pIsLocked>
    <pValue>HeightReg</pValue>
    <pMin>HeightInc</pMin>
    <pMax>HeightMax</pMax>
    <pInc>HeightInc</pInc>
    <Unit>px</Unit>
  </Integer>
  <IntReg Name="HeightReg">
    <Address>0x1000000C</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>
  <IntSwissKnife Name="HeightMax">
    <pVariable Name="SH">SensorHeight</pVariable>
    <pVariable Name="OY">OffsetY</pVariable>
    <Formula>SH - OY</Formula>
  </IntSwissKnife>

  <Integer Name="OffsetX" NameSpace="Standard">
    <ToolTip>Horizontal offset of the region of interest, in pixels</ToolTip>
    <pIsLocked>AcquisitionActive</pIsLocked>
    <pValue>OffsetXReg</pValue>
    <Min>0</Min>
    <pMax>OffsetXMax</pMax>
    <pInc>OffsetXInc</pInc>
    <Unit>px</Unit>
  </Integer>
  <IntReg Name="OffsetXReg">
    <Address>0x10000010</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>
  <IntSwissKnife Name="OffsetXMax">
    <pVariable Name="SW">SensorWidth</pVariable>
    <pVariable Name="W">Width</pVariable>
    <Formula>SW - W</Formula>
  </IntSwissKnife>

  <Integer Name="OffsetY" NameSpace="Standard">
    <ToolTip>Vertical offset of the region of interest, in pixels</ToolTip>
    <pIsLocked>AcquisitionActive</pIsLocked>
    <pValue>OffsetYReg</pValue>
    <Min>0</Min>
    <pMax>OffsetYMax</pMax>
    <pInc>OffsetYInc</pInc>
    <Unit>px</Unit>
  </Integer>
  <IntReg Name="OffsetYReg">
    <Address>0x10000014</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>
  <IntSwissKnife Name="OffsetYMax">
    <pVariable Name="SH">SensorHeight</pVariable>
    <pVariable Name="H">Height</pVariable>
    <Formula>SH - H</Formula>
  </IntSwissKnife>

  <!-- The region's steps: one register per pair of sizes or offsets, x in bits 0..15, y in
       bits 16..31. -->
  <MaskedIntReg Name="WidthInc">
    <Address>0x10000044</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Cachable>WriteThrough</Cachable>
    <LSB>0</LSB>
    <MSB>15</MSB>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </MaskedIntReg>
  <MaskedIntReg Name="HeightInc">
    <Address>0x10000044</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Cachable>WriteThrough</Cachable>
    <LSB>16</LSB>
    <MSB>31</MSB>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </MaskedIntReg>
  <MaskedIntReg Name="OffsetXInc">
    <Address>0x10000048</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Cachable>WriteThrough</Cachable>
    <LSB>0</LSB>
    <MSB>15</MSB>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </MaskedIntReg>
  <MaskedIntReg Name="OffsetYInc">
    <Address>0x10000048</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Cachable>WriteThrough</Cachable>
    <LSB>16</LSB>
    <MSB>31</MSB>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </MaskedIntReg>

  <Enumeration Name="PixelFormat" NameSpace="Standard">
    <ToolTip>Format of the pixels delivered (PFNC)</ToolTip>
    <pIsLocked>AcquisitionActive</pIsLocked>
    <EnumEntry Name="EnumEntry_PixelFormat_Mono8" NameSpace="Standard">
      <Value>0x01080001</Value>
      <Symbolic>Mono8</Symbolic>
    </EnumEntry>
    <EnumEntry Name="EnumEntry_PixelFormat_Mono12" NameSpace="Standard">
      <Value>0x01100005</Value>
      <Symbolic>Mono12</Symbolic>
    </EnumEntry>
    <EnumEntry Name="EnumEntry_PixelFormat_Mono16" NameSpace="Standard">
      <Value>0x01100007</Value>
      <Symbolic>Mono16</Symbolic>
    </EnumEntry>
    <pValue>PixelFormatReg</pValue>
  </Enumeration>
  <IntReg Name="PixelFormatReg">
    <Address>0x10000018</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <Integer Name="PayloadSize" NameSpace="Standard">
    <ToolTip>Bytes of image data per frame</ToolTip>
    <pValue>PayloadSizeReg</pValue>
    <Unit>B</Unit>
  </Integer>
  <IntReg Name="PayloadSizeReg">
    <Address>0x1000001C</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <!-- Acquisition -->
  <StructReg Comment="AcquisitionControl">
    <Address>0x10000020</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Endianess>LittleEndian</Endianess>
    <StructEntry Name="TriggerModeBit">
      <Bit>0</Bit>
    </StructEntry>
    <StructEntry Name="TriggerSourceBits">
      <LSB>4</LSB>
      <MSB>7</MSB>
    </StructEntry>
    <StructEntry Name="AcquisitionModeBits">
      <LSB>8</LSB>
      <MSB>9</MSB>
    </StructEntry>
  </StructReg>

  <Enumeration Name="AcquisitionMode" NameSpace="Standard">
    <ToolTip>Continuous: frames until AcquisitionStop; SingleFrame: one frame</ToolTip>
    <pIsLocked>AcquisitionActive</pIsLocked>
    <EnumEntry Name="EnumEntry_AcquisitionMode_Continuous" NameSpace="Standard">
      <Value>0</Value>
      <Symbolic>Continuous</Symbolic>
    </EnumEntry>
    <EnumEntry Name="EnumEntry_AcquisitionMode_SingleFrame" NameSpace="Standard">
      <Value>1</Value>
      <Symbolic>SingleFrame</Symbolic>
    </EnumEntry>
    <pValue>AcquisitionModeBits</pValue>
  </Enumeration>

  <Enumeration Name="TriggerMode" NameSpace="Standard">
    <ToolTip>On: one frame per trigger; Off: free running</ToolTip>
    <EnumEntry Name="EnumEntry_TriggerMode_Off" NameSpace="Standard">
      <Value>0</Value>
      <Symbolic>Off</Symbolic>
    </EnumEntry>
    <EnumEntry Name="EnumEntry_TriggerMode_On" NameSpace="Standard">
      <Value>1</Value>
      <Symbolic>On</Symbolic>
    </EnumEntry>
    <pValue>TriggerModeBit</pValue>
  </Enumeration>

  <Enumeration Name="TriggerSource" NameSpace="Standard">
    <ToolTip>Where a trigger comes from</ToolTip>
    <EnumEntry Name="EnumEntry_TriggerSource_Software" NameSpace="Standard">
      <Value>0</Value>
      <Symbolic>Software</Symbolic>
    </EnumEntry>
    <pValue>TriggerSourceBits</pValue>
  </Enumeration>

  <Command Name="AcquisitionStart" NameSpace="Standard">
    <ToolTip>Starts the acquisition</ToolTip>
    <pValue>AcquisitionStartReg</pValue>
    <CommandValue>1</CommandValue>
  </Command>
  <IntReg Name="AcquisitionStartReg">
    <Address>0x10000024</Address>
    <Length>4</Length>
    <AccessMode>WO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <Command Name="AcquisitionStop" NameSpace="Standard">
    <ToolTip>Stops the acquisition</ToolTip>
    <pValue>AcquisitionStopReg</pValue>
    <CommandValue>1</CommandValue>
  </Command>
  <IntReg Name="AcquisitionStopReg">
    <Address>0x10000028</Address>
    <Length>4</Length>
    <AccessMode>WO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <Command Name="TriggerSoftware" NameSpace="Standard">
    <ToolTip>Triggers one exposure</ToolTip>
    <pValue>TriggerSoftwareReg</pValue>
    <CommandValue>1</CommandValue>
  </Command>
  <IntReg Name="TriggerSoftwareReg">
    <Address>0x1000002C</Address>
    <Length>4</Length>
    <AccessMode>WO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <Float Name="ExposureTime" NameSpace="Standard">
    <ToolTip>Exposure time in microseconds, applied in steps of 2 µs</ToolTip>
    <pValue>ExposureTimeConverter</pValue>
    <Min>10</Min>
    <Max>10000000</Max>
    <Unit>us</Unit>
  </Float>
  <Converter Name="ExposureTimeConverter">
    <FormulaTo>ROUND(FROM / 2)</FormulaTo>
    <FormulaFrom>TO * 2</FormulaFrom>
    <pValue>ExposureTimeRaw</pValue>
  </Converter>
  <IntReg Name="ExposureTimeRaw">
    <Address>0x10000030</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <!-- Analog -->
  <Float Name="Gain" NameSpace="Standard">
    <ToolTip>Analog gain in dB</ToolTip>
    <pValue>GainReg</pValue>
    <Min>0</Min>
    <Max>24</Max>
    <Unit>dB</Unit>
  </Float>
  <FloatReg Name="GainReg">
    <Address>0x10000034</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Endianess>LittleEndian</Endianess>
  </FloatReg>

  <Float Name="BlackLevel" NameSpace="Standard">
    <ToolTip>Offset added to every pixel, in DN of the 12-bit converter</ToolTip>
    <pValue>BlackLevelConverter</pValue>
    <Min>0</Min>
    <Max>255</Max>
    <Unit>DN</Unit>
  </Float>
  <Converter Name="BlackLevelConverter">
    <FormulaTo>ROUND(FROM * 4)</FormulaTo>
    <FormulaFrom>TO / 4</FormulaFrom>
    <pValue>BlackLevelRaw</pValue>
  </Converter>
  <IntReg Name="BlackLevelRaw">
    <Address>0x10000038</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <!-- Device -->
  <Float Name="DeviceTemperature" NameSpace="Standard">
    <ToolTip>Temperature of the sensor board</ToolTip>
    <pValue>DeviceTemperatureConverter</pValue>
    <Unit>C</Unit>
  </Float>
  <Converter Name="DeviceTemperatureConverter">
    <FormulaTo>ROUND(FROM * 10)</FormulaTo>
    <FormulaFrom>TO / 10</FormulaFrom>
    <pValue>DeviceTemperatureRaw</pValue>
  </Converter>
  <IntReg Name="DeviceTemperatureRaw">
    <Address>0x1000003C</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Signed</Sign>
    <Endianess>LittleEndian</Endianess>
  </IntReg>

  <Boolean Name="AcquisitionActive">
    <pValue>AcquisitionActiveBit</pValue>
    <OnValue>1</OnValue>
    <OffValue>0</OffValue>
  </Boolean>
  <MaskedIntReg Name="AcquisitionActiveBit">
    <Address>0x10000040</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Bit>0</Bit>
    <Sign>Unsigned</Sign>
    <Endianess>LittleEndian</Endianess>
  </MaskedIntReg>

  <Port Name="Device" NameSpace="Standard"/>
</RegisterDescription>
